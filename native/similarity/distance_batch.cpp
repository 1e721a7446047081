#include "similarity/distance_batch.h"

#include <algorithm>
#include <cmath>

#include "motion/joint_angle.h"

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

// |pa[t] - pb[t]|^2 of 3-vectors, in the reference's order: dx^2 + dy^2 + dz^2.
inline Lanes squared_difference(const double* const* pa, const double* const* pb) {
  const Lanes dx = gather(pa, 0) - gather(pb, 0), dy = gather(pa, 1) - gather(pb, 1);
  const Lanes dz = gather(pa, 2) - gather(pb, 2);
  return dx * dx + dy * dy + dz * dz;
}

// One joint's term for the pairs (a[t], b[t]) of one vector.
inline Lanes joint_term(const PoseFeatures& f, int k, const std::int32_t* a, const std::int32_t* b, double nu2) {
  const double* pa[kLanes];
  const double* pb[kLanes];
  for (int t = 0; t < kLanes; ++t) {
    pa[t] = f.rotation(a[t]) + 4 * k;
    pb[t] = f.rotation(b[t]) + 4 * k;
  }
  Lanes vec2, cw;
  joint_angle::relative_rotation(gather(pa, 0), gather(pa, 1), gather(pa, 2), gather(pa, 3), gather(pb, 0),
                                 gather(pb, 1), gather(pb, 2), gather(pb, 3), &vec2, &cw);
  const Lanes sv = lane_sqrt(vec2);
  const Lanes x = joint_angle::atan_quotient(sv, cw);
  // Joint angles above ~66 degrees are rare between similar frames: most
  // vectors skip the range reduction's division.
  const Lanes theta = x[0] > joint_angle::kReduceAbove || x[1] > joint_angle::kReduceAbove
                          ? joint_angle::twice_atan2<true>(sv, cw, x)
                          : joint_angle::twice_atan2<false>(sv, cw, x);
  for (int t = 0; t < kLanes; ++t) {
    pa[t] = f.angular_velocity(a[t]) + 3 * k;
    pb[t] = f.angular_velocity(b[t]) + 3 * k;
  }
  return f.weights[k] * (theta * theta + nu2 * squared_difference(pa, pb));
}

// kVectors vectors side by side: a joint's term is one long chain of
// dependent square root, divisions and polynomial steps, so independent
// chains next to each other keep the floating-point units busy.
constexpr int kVectors = 4;
constexpr int kStep = kLanes * kVectors;

inline void step_distance2(const PoseFeatures& f, const std::int32_t* a, const std::int32_t* b, Lanes* sum) {
  const double mu = f.root_velocity_weight;
  for (int v = 0; v < kVectors; ++v) {
    const double* pa[kLanes];
    const double* pb[kLanes];
    for (int t = 0; t < kLanes; ++t) {
      pa[t] = f.root_velocity(a[v * kLanes + t]);
      pb[t] = f.root_velocity(b[v * kLanes + t]);
    }
    sum[v] = mu * mu * squared_difference(pa, pb);
  }
  const double nu2 = f.velocity_weight * f.velocity_weight;
  for (int k = 0; k < f.joint_count(); ++k) {
#pragma GCC unroll 4
    for (int v = 0; v < kVectors; ++v) sum[v] += joint_term(f, k, a + v * kLanes, b + v * kLanes, nu2);
  }
}

}  // namespace

void feature_distances2(const PoseFeatures& f, const std::int32_t* first, const std::int32_t* second, int count,
                        double* out) {
  std::int32_t a[kStep], b[kStep];
  Lanes sum[kVectors];
  for (int i = 0; i < count; i += kStep) {
    const int n = std::min(kStep, count - i);
    // A short last step repeats its first pair in the spare lanes.
    for (int t = 0; t < kStep; ++t) {
      a[t] = first[i + (t < n ? t : 0)];
      b[t] = second[i + (t < n ? t : 0)];
    }
    step_distance2(f, a, b, sum);
    for (int t = 0; t < n; ++t) out[i + t] = sum[t / kLanes][t % kLanes];
  }
}

}  // namespace mp
