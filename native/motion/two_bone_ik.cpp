#include "motion/two_bone_ik.h"

#include <algorithm>
#include <cmath>

namespace mp {

void two_bone_ik(const Vec3& root, const Vec3& mid, const Vec3& end, const Vec3& goal, const Vec3& fallback_axis,
                 Quat* d_upper, Quat* d_lower, bool given_axis) {
  const Vec3 u = root - mid, v = end - mid;
  const double a = u.norm(), b = v.norm();
  *d_upper = Quat::Identity();
  *d_lower = Quat::Identity();
  if (a < 1e-9 || b < 1e-9) return;
  const double lo = std::abs(a - b) + 1e-6 * (a + b), hi = (a + b) * (1.0 - 1e-6);
  const double d = std::clamp((goal - root).norm(), lo, hi);
  // Knee: change the interior angle so that |end - root| = d.
  Vec3 axis = given_axis ? fallback_axis : u.cross(v);
  if (axis.norm() < 1e-6 * a * b) axis = fallback_axis;
  if (axis.norm() < 1e-12) return;
  axis.normalize();
  const double current = std::atan2(u.cross(v).dot(axis), u.dot(v));
  const double wanted = std::acos(std::clamp((a * a + b * b - d * d) / (2.0 * a * b), -1.0, 1.0));
  const Quat knee(Eigen::AngleAxisd(wanted - current, axis));
  const Vec3 new_end = mid + knee * v;
  // Hip: swing the whole leg so that the end points at the goal.
  const Vec3 from = new_end - root, to = goal - root;
  Quat swing = Quat::Identity();
  if (from.norm() > 1e-12 && to.norm() > 1e-12) swing = Quat::FromTwoVectors(from, to);
  *d_upper = swing;
  *d_lower = swing * knee;
}

}  // namespace mp
