#pragma once
// The frame distance: ONE definition (weights, units, the sum) for the
// build's similarity search (similarity/similarity.h) and the runtime's
// turns inside a segment (runtime/segment_turns.h), which may not see the
// build's rooms (docs/similarity.md, "The frame distance"):
//
//   D(a, b)^2 = sum_k w_k * (theta_k(a, b)^2 + nu^2 * |omega_k(a) - omega_k(b)|^2)
//             + mu^2 * |v(a) - v(b)|^2
//
//   theta_k   geodesic angle [rad] between the two rotations of joint k
//             (joint_angle.h: 2 atan2(|vec|, |w|) of the relative rotation)
//   omega_k   that rotation's angular velocity [rad/s] in its own frame
//   v         pelvis linear velocity [m/s] in its heading frame
//   w_k       joint weights (default_joint_weights), nu [s] and mu [rad s / m]
//             the velocity weights (defaults below).
// With the default weights (summing to 1) D is a weighted RMS angle in
// radians ("weighted radians"), the unit of every similarity threshold.
// Each side gives the features it has: the similarity search from the
// capture takes, the runtime from a library's played samples.
#include <string>
#include <vector>

#include "motion/joint_angle.h"
#include "motion/skeleton.h"

namespace mp {

constexpr double kDefaultVelocityWeight = 0.1;      // nu [s]
constexpr double kDefaultRootVelocityWeight = 0.1;  // mu [rad per m/s]

// Default weights w_k, one per skeleton joint: joints at and below the
// pelvis get 1 / (1 + depth below the pelvis); joints without children (end
// effectors: head, hands, toes; never the pelvis), joints named in
// `ignored_joints` (with their subtrees) and joints above the pelvis get 0;
// scaled to sum to 1. Throws mp::Error for an ignored name not in the skeleton.
std::vector<double> default_joint_weights(const Skeleton& skeleton,
                                          const std::vector<std::string>& ignored_joints = {});

// One frame's features over `joints` weighted joints: rotations (w, x, y, z)
// joint after joint, their angular velocities (x, y, z) [rad/s] joint after
// joint, the pelvis velocity (x, y, z) [m/s]. T is double or float (read as double).
template <typename T>
struct FrameFeatures {
  const T* rotations;
  const T* angular_velocities;
  const T* root_velocity;
};

// Joint k's term of D(a, b)^2, w_k * (theta_k^2 + nu^2 |omega_k(a) - omega_k(b)|^2),
// from that joint's rotations (w, x, y, z) and angular velocities; nu2 = nu * nu.
// (A term depends on the two frames only, so a caller comparing one frame
// with many may keep terms per frame: summed in the same order they give
// frame_distance2's value to the bit.)
template <typename T>
inline double frame_distance_term(const T* qa, const T* qb, const T* u, const T* v, double weight, double nu2) {
  const double pa[4] = {static_cast<double>(qa[0]), static_cast<double>(qa[1]), static_cast<double>(qa[2]),
                        static_cast<double>(qa[3])};
  const double pb[4] = {static_cast<double>(qb[0]), static_cast<double>(qb[1]), static_cast<double>(qb[2]),
                        static_cast<double>(qb[3])};
  const double theta2 = joint_angle::angle2(pa, pb);
  const double dx = static_cast<double>(u[0]) - v[0], dy = static_cast<double>(u[1]) - v[1],
               dz = static_cast<double>(u[2]) - v[2];
  return weight * (theta2 + nu2 * (dx * dx + dy * dy + dz * dz));
}

// The pelvis velocity term mu^2 |v(a) - v(b)|^2, where the sum starts.
template <typename T>
inline double root_velocity_term(const T* va, const T* vb, double mu) {
  const double dx = static_cast<double>(va[0]) - vb[0], dy = static_cast<double>(va[1]) - vb[1],
               dz = static_cast<double>(va[2]) - vb[2];
  return mu * mu * (dx * dx + dy * dy + dz * dz);
}

// D(a, b)^2 with `weights` w_k of the `joints` feature joints. Stops early
// (returning a value > limit2) once the partial sum exceeds `limit2`. The
// lower frame goes first (the angle is not symmetric to the last bit).
template <typename T>
inline double frame_distance2(const FrameFeatures<T>& a, const FrameFeatures<T>& b, const double* weights,
                              int joints, double nu, double mu, double limit2) {
  const double nu2 = nu * nu;
  double sum = root_velocity_term(a.root_velocity, b.root_velocity, mu);
  for (int k = 0; k < joints && sum <= limit2; ++k)
    sum += frame_distance_term(a.rotations + 4 * k, b.rotations + 4 * k, a.angular_velocities + 3 * k,
                               b.angular_velocities + 3 * k, weights[k], nu2);
  return sum;
}

}  // namespace mp
