// common/angles.h: wrap_angle gives std::remainder's bits. Its shortcut for
// angles within one turn of (-pi, pi] must agree bit for bit with the
// remainder form the tile builder and the library files were made with.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "check.h"
#include "common/angles.h"

using namespace mp;

namespace {

// The wrap as it was before the shortcut: std::remainder for every angle
// outside (-pi, pi], then -pi moved to pi.
double wrap_by_remainder(double a) {
  if (a > -M_PI && a <= M_PI) return a;
  a = std::remainder(a, 2.0 * M_PI);
  return a <= -M_PI ? a + 2.0 * M_PI : a;
}

std::uint64_t bits(double v) {
  std::uint64_t b;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

// Same bits (NaN: both NaN), and inside (-pi, pi] for finite angles.
int mismatches(const std::vector<double>& angles) {
  int bad = 0;
  for (const double a : angles) {
    const double got = wrap_angle(a), want = wrap_by_remainder(a);
    const bool same = std::isnan(want) ? std::isnan(got) : bits(got) == bits(want);
    const bool inside = !std::isfinite(a) || (got > -M_PI && got <= M_PI);
    if (!same || !inside) {
      if (bad < 5) std::fprintf(stderr, "wrap_angle(%.17g) = %.17g, remainder form %.17g\n", a, got, want);
      ++bad;
    }
  }
  return bad;
}

// v and its neighbours up to `ulps` representable steps either way.
void add_neighbours(std::vector<double>& out, double v, int ulps) {
  out.push_back(v);
  double up = v, down = v;
  for (int i = 0; i < ulps; ++i) {
    up = std::nextafter(up, std::numeric_limits<double>::infinity());
    down = std::nextafter(down, -std::numeric_limits<double>::infinity());
    out.push_back(up);
    out.push_back(down);
  }
}

}  // namespace

TEST(three_pi_is_exactly_one_and_a_half_turns) {
  // The shortcut's bounds: 3 pi as a double is 1.5 x (2 pi), no rounding.
  CHECK(3.0 * M_PI == 1.5 * (2.0 * M_PI));
  CHECK(3.0 * M_PI - 2.0 * M_PI == M_PI);
}

TEST(wrap_angle_matches_remainder_at_the_edges) {
  std::vector<double> angles;
  // Around every multiple of pi from -8 pi to 8 pi (the shortcut's bounds
  // -3 pi, -pi, pi, 3 pi among them), as the double products and as the
  // doubles k x pi rounds to from above and below.
  for (int k = -8; k <= 8; ++k) {
    add_neighbours(angles, k * M_PI, 64);
    add_neighbours(angles, static_cast<double>(k) * 2.0 * M_PI / 2.0, 4);
  }
  for (const double v : {0.0, -0.0, std::numeric_limits<double>::denorm_min(), -std::numeric_limits<double>::denorm_min(),
                         std::numeric_limits<double>::min(), 1e-300, -1e-300, 1e300, -1e300,
                         std::numeric_limits<double>::max(), -std::numeric_limits<double>::max(),
                         std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
                         std::numeric_limits<double>::quiet_NaN()})
    angles.push_back(v);
  CHECK(mismatches(angles) == 0);
  // The bounds themselves: pi stays, -pi and 3 pi go to pi, -3 pi to pi.
  CHECK(wrap_angle(M_PI) == M_PI);
  CHECK(wrap_angle(-M_PI) == M_PI);
  CHECK(wrap_angle(3.0 * M_PI) == M_PI);
  CHECK(wrap_angle(-3.0 * M_PI) == M_PI);
  // A zero remainder keeps the sign of the angle: -2 pi wraps to -0.
  CHECK(wrap_angle(-2.0 * M_PI) == 0.0 && std::signbit(wrap_angle(-2.0 * M_PI)));
  CHECK(wrap_angle(2.0 * M_PI) == 0.0 && !std::signbit(wrap_angle(2.0 * M_PI)));
}

TEST(wrap_angle_matches_remainder_on_random_angles) {
  std::mt19937_64 rng(20261218);
  std::vector<double> angles;
  // Mostly the shortcut's range (a heading plus a turn, and the float sums
  // sample playback wraps), then well past it, then magnitudes of every
  // exponent.
  std::uniform_real_distribution<double> near(-3.5 * M_PI, 3.5 * M_PI), far(-40.0 * M_PI, 40.0 * M_PI);
  for (int i = 0; i < 2000000; ++i) angles.push_back(near(rng));
  for (int i = 0; i < 200000; ++i) angles.push_back(far(rng));
  for (int i = 0; i < 200000; ++i) {
    std::uint64_t b = rng();
    double v;
    std::memcpy(&v, &b, sizeof v);
    angles.push_back(v);
  }
  // float angles as the playback makes them (a float yaw plus a double edit).
  std::uniform_real_distribution<float> yaw(-static_cast<float>(3.0 * M_PI), static_cast<float>(3.0 * M_PI));
  for (int i = 0; i < 200000; ++i) angles.push_back(static_cast<double>(yaw(rng)) + near(rng) * 1e-3);
  CHECK(mismatches(angles) == 0);
}
