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

// Two-bone IK about a fixed knee hinge: the lower bone turns about `axis`
// (unit, world) through `mid` only, by the smallest angle that puts the end
// at distance |goal - root| from the root while the knee stays bent the
// positive way about the axis (u x v along the axis, u = root - mid, v = end
// - mid), then the whole limb swings about the root onto the goal. Closed
// form, no trigonometric calls (u . v(theta) = A + B cos(theta) + C
// sin(theta) is solved for the wanted distance): it runs per character and
// frame. Outputs world pre-rotations: upper' = d_upper * upper, lower' =
// d_upper * d_knee * lower. Returns false (outputs unset) when no turn about
// the axis reaches that distance (the lower bone far out of the hinge's
// plane): the caller falls back to two_bone_ik_t.
template <typename S>
bool hinge_two_bone_ik_t(const Eigen::Matrix<S, 3, 1>& root, const Eigen::Matrix<S, 3, 1>& mid,
                         const Eigen::Matrix<S, 3, 1>& end, const Eigen::Matrix<S, 3, 1>& goal,
                         const Eigen::Matrix<S, 3, 1>& axis, Eigen::Quaternion<S>* d_upper,
                         Eigen::Quaternion<S>* d_knee) {
  using V = Eigen::Matrix<S, 3, 1>;
  using Q = Eigen::Quaternion<S>;
  const V u = root - mid, v = end - mid;
  const S a2 = u.squaredNorm(), b2 = v.squaredNorm(), a = std::sqrt(a2), b = std::sqrt(b2);
  if (a < S(1e-9) || b < S(1e-9)) return false;
  const S lo = std::abs(a - b) + S(1e-6) * (a + b), hi = (a + b) * (S(1) - S(1e-6));
  const V to = goal - root;
  const S d = std::clamp(std::sqrt(to.squaredNorm()), lo, hi);
  const V vp = axis * axis.dot(v), vq = v - vp, vr = axis.cross(vq);
  const S A = u.dot(vp), B = u.dot(vq), C = u.dot(vr), rho = std::sqrt(B * B + C * C);
  if (rho < S(1e-6) * a * b) return false;
  const S c = (S(0.5) * (a2 + b2 - d * d) - A) / rho;
  if (c < S(-1) || c > S(1)) return false;
  const S s = std::sqrt(S(1) - c * c), cp = B / rho, sp = C / rho;
  // theta = phi +- alpha (cos phi = cp, cos alpha = c): both candidates' cos and sin.
  const S cos1 = cp * c - sp * s, sin1 = sp * c + cp * s, cos2 = cp * c + sp * s, sin2 = sp * c - cp * s;
  const V uxq = u.cross(vq), uxr = u.cross(vr);
  const S bp = axis.dot(u.cross(vp)), bq = axis.dot(uxq), br = axis.dot(uxr);  // bend = bp + cos bq + sin br
  const bool pos1 = bp + cos1 * bq + sin1 * br > 0, pos2 = bp + cos2 * bq + sin2 * br > 0;
  const bool first = pos1 != pos2 ? pos1 : cos1 >= cos2;
  const S co = first ? cos1 : cos2, si = first ? sin1 : sin2;
  const S hc = std::sqrt(std::max(S(0), S(0.5) * (S(1) + co)));
  const S hs = std::copysign(std::sqrt(std::max(S(0), S(0.5) * (S(1) - co))), si);
  *d_knee = Q(hc, hs * axis.x(), hs * axis.y(), hs * axis.z());
  const V from = mid + vp + co * vq + si * vr - root;  // the end after the knee's turn
  // The shortest swing from `from` onto `to`: (|f| |t| + f.t, f x t), normalised.
  const S ff = from.squaredNorm(), tt = to.squaredNorm();
  *d_upper = Q::Identity();
  if (ff > S(1e-24) && tt > S(1e-24)) {
    const S w = std::sqrt(ff * tt) + from.dot(to);
    if (w > S(1e-6) * std::sqrt(ff * tt)) {
      const V x = from.cross(to);
      *d_upper = Q(w, x.x(), x.y(), x.z()).normalized();
    } else {
      *d_upper = Q::FromTwoVectors(from, to);  // nearly opposite: any perpendicular axis
    }
  }
  return true;
}

// The retargeter's double-precision form.
void two_bone_ik(const Vec3& root, const Vec3& mid, const Vec3& end, const Vec3& goal, const Vec3& fallback_axis,
                 Quat* d_upper, Quat* d_lower, bool given_axis = false);

}  // namespace mp
