#pragma once
// A cheap lower bound on the joint terms of the frame distance
// (frame_distance.h), from 16 floats per frame, so a search comparing one
// frame with many can drop most of them without the exact terms (one cache
// line per frame instead of every joint's rotation and rate, and no angle).
//
// Each frame's features map to a Euclidean vector X: per weighted joint k,
// 2 sqrt(w_k) q_k (the unit rotation) and sqrt(w_k) nu omega_k, so that
//   sum_k w_k (theta_k^2 + nu^2 |omega_k(a) - omega_k(b)|^2) >= |X(a) - X(b)|^2
// because theta^2 >= 16 sin^2(theta / 4) = 4 |q_a - q_b|^2 for the nearer
// of the two signs of q_b. The signs are fixed per joint towards a mean
// rotation when every frame's rotation lies within 90 degrees of it (then
// any two are within 180 degrees: the fixed signs are the nearer ones);
// a joint that roams further uses |components| (a bound for either sign).
// X is projected on its main principal axes (an orthogonal projection never
// lengthens a vector), kept in float; the bound gives up a slack that covers
// the float rounding of the projection and of its own sum, so it never
// exceeds the terms' sum as frame_distance_term computes it.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace mp {

class FrameDistanceBound {
 public:
  static constexpr int kAxes = 16;  // principal axes kept (padded with 0 when the features have fewer)

  struct Projected {
    float axis[kAxes];
    double slack;  // [weighted rad] what the bound gives up for rounding, with this frame on one side
  };

  FrameDistanceBound() = default;
  // `rotations` frames x joints x 4 (w, x, y, z), `rates` frames x joints x 3
  // [rad/s], `weights` the joints' w_k, nu [s] the velocity weight.
  FrameDistanceBound(const std::vector<float>& rotations, const std::vector<float>& rates, int joints,
                     const std::vector<double>& weights, double nu);

  // A frame's features (rotations joints x 4, rates joints x 3), projected.
  Projected project(const float* rotations, const float* rates) const;
  // The squared distance of the two projections in float, dd: the joint
  // terms' sum between `a` and frame `frame` of the tables is never below
  // (sqrt(dd) * kShrink - a.slack)^2 (lower_bound2). NaN features give NaN.
  float squared_gap(const Projected& a, std::int64_t frame) const {
    const float* b = &rows_[static_cast<size_t>(frame) * kAxes];
    float part[4] = {0, 0, 0, 0};  // four running sums: no chain of 16 dependent adds (and SIMD lanes)
    for (int i = 0; i < kAxes; i += 4)
      for (int l = 0; l < 4; ++l) {
        const float d = a.axis[i + l] - b[i + l];
        part[l] += d * d;
      }
    return (part[0] + part[1]) + (part[2] + part[3]);
  }
  // Float sums and differences in any order: relative error below 20 * 2^-24
  // on dd, half of it after the square root; kShrink gives up 1e-5, which
  // also covers a caller's few double operations on the result.
  static constexpr double kShrink = 1 - 1e-5;
  // A value never above the sum of the joint terms between `a` and frame
  // `frame` (0 when nothing can be said; NaN features give NaN).
  double lower_bound2(const Projected& a, std::int64_t frame) const {
    const double d = std::sqrt(static_cast<double>(squared_gap(a, frame))) * kShrink - a.slack;
    return d > 0 ? d * d : (d == d ? 0.0 : d);
  }

 private:
  void embed(const float* rotations, const float* rates, double* x) const;  // dims = 7 per joint
  void embed_joint(size_t k, const float* q, const float* rate, double* out) const;  // its 7

  int joints_ = 0;
  std::vector<double> scale_q_, scale_v_;  // per joint: 2 sqrt(w_k) (0 for an excluded joint), sqrt(w_k) nu
  std::vector<double> mean_q_;             // per joint: the rotation the signs are fixed towards
  std::vector<char> sign_free_;            // per joint: 1 when it uses |components|
  std::vector<double> center_;             // the embedding's mean (dims)
  std::vector<double> axes_;               // kAxes x dims, row-major (orthonormal rows, zero rows as padding)
  std::vector<float> rows_;                // frames x kAxes
  double max_norm_ = 0;                    // largest |row|
};

}  // namespace mp
