#include "motion/quat.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace mp {

Quat slerp_shortest(const Quat& a, const Quat& b, double t) {
  // Eigen's slerp already takes the shorter arc; normalise against drift.
  return a.slerp(t, b).normalized();
}

double rotation_angle_between(const Quat& a, const Quat& b) {
  // atan2 of the relative rotation's vector and scalar parts: exact for tiny
  // angles, where 2 acos(|a.b|) cannot resolve anything below ~3e-8 rad.
  const Quat d = a.conjugate() * b;
  return 2.0 * std::atan2(d.vec().norm(), std::abs(d.w()));
}

Quat y_up_to_z_up() { return axis_rotation(0, M_PI / 2.0); }

Quat quat_from_euler(const int order[3], const double angles[3]) {
  return (axis_rotation(order[0], angles[0]) * axis_rotation(order[1], angles[1]) *
          axis_rotation(order[2], angles[2]))
      .normalized();
}

void euler_from_quat(const Quat& q, const int order[3], double angles[3]) {
  // R = R_i(a) R_j(b) R_k(c) with (i, j, k) a permutation. Read the angles off
  // the rotation matrix; `sign` is +1 for cyclic (XYZ, YZX, ZXY) orders.
  const int i = order[0], j = order[1], k = order[2];
  const double sign = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;
  const Eigen::Matrix3d m = q.normalized().toRotationMatrix();
  // a from the two entries sin a cos b, cos a cos b; b with |cos b| taken from
  // entries that do not involve sin b (accurate right up to gimbal lock,
  // where asin would lose half the digits); c from R_i(a)^T R = R_j(b) R_k(c),
  // so that whatever a came out near the lock (only a +/- c is defined there),
  // c completes it to the exact rotation (as Eigen's eulerAngles does).
  angles[0] = std::atan2(-sign * m(j, k), m(k, k));
  angles[1] = std::atan2(sign * m(i, k), std::hypot(m(i, i), m(i, j)));
  const Eigen::Matrix3d rest = axis_rotation(i, angles[0]).toRotationMatrix().transpose() * m;
  angles[2] = std::atan2(sign * rest(j, i), rest(j, j));
}

}  // namespace mp
