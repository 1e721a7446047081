#include "similarity/distance_batch.h"

#include <algorithm>
#include <cmath>

#include "similarity/joint_angle.h"

#if defined(__SSE2__)
#include <immintrin.h>
#endif

namespace mp {

namespace {

// Two pairs per step, one per lane of a GCC/Clang vector of two doubles
// (SSE2 on x86-64, NEON on ARM). No FMA: the sums must round exactly like
// the scalar reference (joint_angle.h).
constexpr int kLanes = 2;
typedef double Lanes __attribute__((vector_size(kLanes * sizeof(double))));

// The exact IEEE square root of each lane (std::sqrt would not vectorise
// while it may set errno; its argument here is a sum of squares).
inline Lanes lane_sqrt(Lanes v) {
#if defined(__SSE2__)
  return _mm_sqrt_pd(v);
#else
  return Lanes{std::sqrt(v[0]), std::sqrt(v[1])};
#endif
}

// Component c of each lane's row: rows[t][c].
inline Lanes gather(const double* const* rows, int c) { return Lanes{rows[0][c], rows[1][c]}; }

inline Lanes lanes_distance2(const PoseFeatures& f, const std::int32_t* a, const std::int32_t* b) {
  const double* pa[kLanes];
  const double* pb[kLanes];
  for (int t = 0; t < kLanes; ++t) pa[t] = f.root_velocity(a[t]), pb[t] = f.root_velocity(b[t]);
  const Lanes vx = gather(pa, 0) - gather(pb, 0), vy = gather(pa, 1) - gather(pb, 1), vz = gather(pa, 2) - gather(pb, 2);
  const double mu = f.root_velocity_weight;
  Lanes sum = mu * mu * (vx * vx + vy * vy + vz * vz);
  const double nu2 = f.velocity_weight * f.velocity_weight;
  for (int k = 0; k < f.joint_count(); ++k) {
    for (int t = 0; t < kLanes; ++t) pa[t] = f.rotation(a[t]) + 4 * k, pb[t] = f.rotation(b[t]) + 4 * k;
    Lanes vec2, cw;
    joint_angle::relative_rotation(gather(pa, 0), gather(pa, 1), gather(pa, 2), gather(pa, 3), gather(pb, 0),
                                   gather(pb, 1), gather(pb, 2), gather(pb, 3), &vec2, &cw);
    const Lanes sv = lane_sqrt(vec2);
    const Lanes x = joint_angle::atan_quotient(sv, cw);
    // Joint angles above ~66 degrees are rare between similar frames: most
    // steps skip the range reduction's division.
    const Lanes theta = x[0] > joint_angle::kReduceAbove || x[1] > joint_angle::kReduceAbove
                            ? joint_angle::twice_atan2<true>(sv, cw, x)
                            : joint_angle::twice_atan2<false>(sv, cw, x);
    for (int t = 0; t < kLanes; ++t) pa[t] = f.angular_velocity(a[t]) + 3 * k, pb[t] = f.angular_velocity(b[t]) + 3 * k;
    const Lanes dx = gather(pa, 0) - gather(pb, 0), dy = gather(pa, 1) - gather(pb, 1), dz = gather(pa, 2) - gather(pb, 2);
    sum += f.weights[k] * (theta * theta + nu2 * (dx * dx + dy * dy + dz * dz));
  }
  return sum;
}

}  // namespace

void feature_distances2(const PoseFeatures& f, const std::int32_t* first, const std::int32_t* second, int count,
                        double* out) {
  std::int32_t a[kLanes], b[kLanes];
  for (int i = 0; i < count; i += kLanes) {
    const int n = std::min(kLanes, count - i);
    // A short last batch repeats its first pair in the spare lanes.
    for (int t = 0; t < kLanes; ++t) {
      a[t] = first[i + (t < n ? t : 0)];
      b[t] = second[i + (t < n ? t : 0)];
    }
    const Lanes sum = lanes_distance2(f, a, b);
    for (int t = 0; t < n; ++t) out[i + t] = sum[t];
  }
}

}  // namespace mp
