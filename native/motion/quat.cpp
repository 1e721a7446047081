#include "motion/quat.h"

#include <algorithm>
#include <cmath>

namespace mp {

Quat slerp_shortest(const Quat& a, const Quat& b, double t) {
  // Eigen's slerp already takes the shorter arc; normalise against drift.
  return a.slerp(t, b).normalized();
}

double rotation_angle_between(const Quat& a, const Quat& b) {
  const double d = std::min(1.0, std::abs(a.dot(b)));
  return 2.0 * std::acos(d);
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
  const double sb = std::clamp(sign * m(i, k), -1.0, 1.0);
  angles[1] = std::asin(sb);
  if (std::abs(sb) < 1.0 - 1e-12) {
    angles[0] = std::atan2(-sign * m(j, k), m(k, k));
    angles[2] = std::atan2(-sign * m(i, j), m(i, i));
  } else {
    // Gimbal lock: only a[0] +/- a[2] is defined; put it all in a[0].
    angles[2] = 0.0;
    angles[0] = std::atan2(sign * m(k, j), m(j, j));
  }
}

}  // namespace mp
