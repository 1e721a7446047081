// motion/euler_quat.h against independent references: the half-angle sines
// and cosines against long double sinl/cosl (within 1.5 ulp, over mocap-like
// decimals, multiples of 90 degrees, tiny and huge angles), the vectorised
// loop against the scalar form bit for bit, and the composed quaternions
// against Eigen's products of libm's axis rotations (rounding level).
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "check.h"
#include "motion/euler_quat.h"
#include "motion/quat.h"

using namespace mp;

namespace {

// |got - want| in units of the last place of the double nearest want.
double ulps(double got, long double want) {
  const double w = std::fabs(static_cast<double>(want));
  const double unit = w == 0.0 ? 4.9e-324 : std::nextafter(w, INFINITY) - w;
  return static_cast<double>(std::fabs(static_cast<long double>(got) - want) / unit);
}

std::vector<double> test_angles() {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> degrees(-720.0, 720.0);
  std::vector<double> out;
  for (int i = 0; i < 200000; ++i) {
    const double d = degrees(rng);
    out.push_back(std::round(d * 1e6) / 1e6 * (M_PI / 180.0));  // "-175.613831" as read
    out.push_back(std::round(d / 90.0) * 90.0 * (M_PI / 180.0));  // multiples of 90 degrees
    out.push_back(d * 1e-9);                                      // near zero
  }
  for (double a : {0.0, -0.0, M_PI, -M_PI, 2 * M_PI, 1e-300, 5e-324, 1.9e5, -2.1e5, 1e10, -1e300})
    out.push_back(a);  // (beyond 2e5 rad: libm's range reduction)
  return out;
}

}  // namespace

TEST(half_angle_sin_cos_is_within_rounding_of_the_exact_values) {
  const std::vector<double> a = test_angles();
  std::vector<double> s(a.size()), c(a.size());
  half_angle_sin_cos(a.data(), static_cast<std::int64_t>(a.size()), s.data(), c.data());
  double worst = 0.0, worst_abs = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    const long double half = static_cast<long double>(0.5 * a[i]);
    const long double ws = sinl(half), wc = cosl(half);
    worst = std::max({worst, ulps(s[i], ws), ulps(c[i], wc)});
    worst_abs = std::max({worst_abs, static_cast<double>(std::fabs(s[i] - ws)), static_cast<double>(std::fabs(c[i] - wc))});
  }
  std::fprintf(stderr, "  %zu angles: worst %.3f ulp, %.3g absolute\n", a.size(), worst, worst_abs);
  CHECK(worst <= 1.5);
  CHECK(worst_abs <= 1.2e-16);
}

TEST(one_angle_at_a_time_gives_the_loop_s_bits) {
  // The reader runs the loop over a frame's angles; library playback and
  // the tests call it for one joint: the same bits either way.
  const std::vector<double> a = test_angles();
  std::vector<double> s(a.size()), c(a.size());
  half_angle_sin_cos(a.data(), static_cast<std::int64_t>(a.size()), s.data(), c.data());
  int mismatches = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    double s1, c1;
    half_angle_sin_cos(&a[i], 1, &s1, &c1);
    mismatches += std::memcmp(&s1, &s[i], sizeof s1) != 0 || std::memcmp(&c1, &c[i], sizeof c1) != 0;
  }
  CHECK(mismatches == 0);
}

TEST(euler_quat_matches_eigen_products_of_libm_rotations) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> degrees(-400.0, 400.0);
  double worst = 0.0;
  for (int i = 0; i < 100000; ++i) {
    const int count = 1 + i % 3;
    int axes[3];
    double angles[3];
    for (int r = 0; r < 3; ++r) {
      axes[r] = static_cast<int>(rng() % 3);
      angles[r] = std::round(degrees(rng) * 1e6) / 1e6 * (M_PI / 180.0);
    }
    Quat want = axis_rotation(axes[0], angles[0]);
    for (int r = 1; r < count; ++r) want = want * axis_rotation(axes[r], angles[r]);
    want.normalize();
    const Quat got = euler_quat(axes, angles, count);
    worst = std::max(worst, (got.coeffs() - want.coeffs()).cwiseAbs().maxCoeff());
  }
  std::fprintf(stderr, "  worst component difference %.3g\n", worst);
  CHECK(worst <= 1e-15);
  const int none[1] = {0};
  const Quat identity = euler_quat(none, static_cast<const double*>(nullptr), 0);
  CHECK(identity.w() == 1.0 && identity.x() == 0.0 && identity.y() == 0.0 && identity.z() == 0.0);
}
