#pragma once
// Quaternion helpers on the storage order used everywhere in MotionPatch:
// (w, x, y, z), as Blender stores rotation_quaternion. Eigen's Quaterniond
// constructor takes (w, x, y, z) too, but its coeffs() are (x, y, z, w), so
// all conversions go through these two functions and nowhere else.
#include <Eigen/Geometry>

namespace mp {

using Vec3 = Eigen::Vector3d;
using Quat = Eigen::Quaterniond;

inline Quat load_quat(const double* wxyz) { return Quat(wxyz[0], wxyz[1], wxyz[2], wxyz[3]); }

inline void store_quat(const Quat& q, double* wxyz) {
  wxyz[0] = q.w();
  wxyz[1] = q.x();
  wxyz[2] = q.y();
  wxyz[3] = q.z();
}

inline Vec3 load_vec3(const double* xyz) { return Vec3(xyz[0], xyz[1], xyz[2]); }
inline void store_vec3(const Vec3& v, double* xyz) {
  xyz[0] = v.x();
  xyz[1] = v.y();
  xyz[2] = v.z();
}

// Rotation by `angle` radians about coordinate axis 0 (X), 1 (Y) or 2 (Z).
inline Quat axis_rotation(int axis, double angle) {
  return Quat(Eigen::AngleAxisd(angle, Vec3::Unit(axis)));
}

// Shortest-arc spherical interpolation; t in [0, 1].
Quat slerp_shortest(const Quat& a, const Quat& b, double t);

// Geodesic angle between two rotations, in radians, in [0, pi].
double rotation_angle_between(const Quat& a, const Quat& b);

// The fixed rotation taking BVH's Y-up world (forward -Z) to Blender's Z-up
// world (forward Y): +90 degrees about X, i.e. (x, y, z) -> (x, -z, y).
// This is what Blender's BVH importer applies with its default
// axis_forward='-Z', axis_up='Y'.
Quat y_up_to_z_up();

// Euler angles (radians) applied in `order` (axis indices, outermost first:
// the rotation is R(order[0], a[0]) * R(order[1], a[1]) * R(order[2], a[2])),
// which is how BVH channel lists are read left to right.
Quat quat_from_euler(const int order[3], const double angles[3]);

// Inverse of quat_from_euler for Tait-Bryan orders (all three axes distinct).
void euler_from_quat(const Quat& q, const int order[3], double angles[3]);

}  // namespace mp
