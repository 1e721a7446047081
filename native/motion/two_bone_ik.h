#pragma once
// Two-bone limb IK (hip-knee-ankle), one implementation for the retargeter's
// foot IK (retarget/retarget.cpp, double) and the crowd's contact locking
// (runtime/foot_lock.cpp, float: it runs per character and frame).
#include <algorithm>
#include <cmath>

#include "motion/quat.h"

namespace mp {

// Two-bone IK: world rotations of the upper (thigh) and lower (shin) bones
// so that the end (ankle) reaches `goal` from `root` (hip), bending in the
// current knee plane (`fallback_axis` when the leg is straight; always about
// `fallback_axis` with given_axis, for legs near straight, whose current
// plane is noise and would turn the knee sideways), so the knee keeps its
// direction. Lengths are kept; the leg never straightens past (1 - 1e-6) of
// its length, and unreachable goals are approached along the line. Returns
// the world pre-rotations applied: upper' = d_upper * upper, lower' =
// d_lower * lower.
template <typename S>
void two_bone_ik_t(const Eigen::Matrix<S, 3, 1>& root, const Eigen::Matrix<S, 3, 1>& mid,
                   const Eigen::Matrix<S, 3, 1>& end, const Eigen::Matrix<S, 3, 1>& goal,
                   const Eigen::Matrix<S, 3, 1>& fallback_axis, Eigen::Quaternion<S>* d_upper,
                   Eigen::Quaternion<S>* d_lower, bool given_axis = false) {
  using V = Eigen::Matrix<S, 3, 1>;
  using Q = Eigen::Quaternion<S>;
  const V u = root - mid, v = end - mid;
  const S a = u.norm(), b = v.norm();
  *d_upper = Q::Identity();
  *d_lower = Q::Identity();
  if (a < S(1e-9) || b < S(1e-9)) return;
  const S lo = std::abs(a - b) + S(1e-6) * (a + b), hi = (a + b) * (S(1) - S(1e-6));
  const S d = std::clamp((goal - root).norm(), lo, hi);
  // Knee: change the interior angle so that |end - root| = d.
  V axis = given_axis ? fallback_axis : u.cross(v);
  if (axis.norm() < S(1e-6) * a * b) axis = fallback_axis;
  if (axis.norm() < S(1e-12)) return;
  axis.normalize();
  const S current = std::atan2(u.cross(v).dot(axis), u.dot(v));
  const S wanted = std::acos(std::clamp((a * a + b * b - d * d) / (S(2) * a * b), S(-1), S(1)));
  const Q knee(Eigen::AngleAxis<S>(wanted - current, axis));
  const V new_end = mid + knee * v;
  // Hip: swing the whole leg so that the end points at the goal.
  const V from = new_end - root, to = goal - root;
  Q swing = Q::Identity();
  if (from.norm() > S(1e-12) && to.norm() > S(1e-12)) swing = Q::FromTwoVectors(from, to);
  *d_upper = swing;
  *d_lower = swing * knee;
}

// The retargeter's double-precision form.
void two_bone_ik(const Vec3& root, const Vec3& mid, const Vec3& end, const Vec3& goal, const Vec3& fallback_axis,
                 Quat* d_upper, Quat* d_lower, bool given_axis = false);

}  // namespace mp
