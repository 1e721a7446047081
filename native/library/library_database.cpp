#include "library/library_database.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>

#include "common/error.h"
#include "library/rotation_terms.h"
#include "motion/euler_quat.h"

namespace mp {

namespace {

using rotation_terms::Mat3;
using rotation_terms::quat_matrix;

// v written with `format` (std::to_chars: locale-free, correctly rounded)
// and read back as the BVH reader reads numbers.
double rounded(double v, std::chars_format format, int precision) {
  char buf[512];
  const auto written = std::to_chars(buf, buf + sizeof buf, v, format, precision);
  if (written.ec != std::errc()) return v;
  double out = v;
  std::from_chars(buf, written.ptr, out);
  return out;
}
double digits9(double v) { return rounded(v, std::chars_format::general, 9); }
double decimals6(double v) { return rounded(v, std::chars_format::fixed, 6); }

// Blender axes -> file axes (C^T, C = (x, y, z) -> (x, -z, y)) applied to a rotation.
Mat3 to_file_axes(const Mat3& m) {
  static const Mat3 ct = {{{1, 0, 0}, {0, 0, 1}, {0, -1, 0}}};
  return rotation_terms::times(ct, m);
}

// R = Rz(a) Rx(b) Ry(c): (a, b, c) in degrees.
std::array<double, 3> euler_zxy_degrees(const Mat3& m) {
  const double to_degrees = 180.0 / M_PI;
  const double x = std::asin(std::min(1.0, std::max(-1.0, m[2][1])));
  const double z = std::atan2(-m[0][1], m[1][1]);
  const double y = std::atan2(-m[2][0], m[2][2]);
  return {z * to_degrees, x * to_degrees, y * to_degrees};
}

// The library skeleton as it reads back from BVH text: Z X Y rotation
// channels (joint 0 positions first), End Sites on the leaves only.
Skeleton bvh_skeleton(const Skeleton& s) {
  Skeleton out = s;
  const std::vector<std::vector<int>> children = s.children();
  for (size_t j = 0; j < out.joints.size(); ++j) {
    Joint& joint = out.joints[j];
    for (int k = 0; k < 3; ++k) joint.offset[k] = digits9(joint.offset[k]);
    joint.channels = {Channel::Zrotation, Channel::Xrotation, Channel::Yrotation};
    if (j == 0) joint.channels.insert(joint.channels.begin(), {Channel::Xposition, Channel::Yposition, Channel::Zposition});
    const bool leaf = children[j].empty();
    if (leaf && !(s.joints[j].has_end_site && s.joints[j].end_site.allFinite())) joint.end_site = Vec3(0.0, 0.05, 0.0);
    for (int k = 0; k < 3 && leaf; ++k) joint.end_site[k] = digits9(joint.end_site[k]);
    joint.has_end_site = leaf;
    if (!leaf) joint.end_site = Vec3::Zero();
  }
  return out;
}

// Joints in depth-first nesting order (children in index order) = 0, 1, 2, ...
bool in_nesting_order(const Skeleton& s) {
  const std::vector<std::vector<int>> children = s.children();
  std::vector<int> stack{0}, order;
  while (!stack.empty()) {
    const int j = stack.back();
    stack.pop_back();
    order.push_back(j);
    for (auto it = children[static_cast<size_t>(j)].rbegin(); it != children[static_cast<size_t>(j)].rend(); ++it)
      stack.push_back(*it);
  }
  for (size_t i = 0; i < order.size(); ++i)
    if (order[i] != static_cast<int>(i)) return false;
  return order.size() == s.joints.size();
}

void fill_frame(const LibraryMotion& m, int source, int f, Database& db) {
  const int J = m.skeleton.size();
  const float* q = m.rotations.data() + static_cast<size_t>(source) * static_cast<size_t>(J) * 4;
  const int order[3] = {2, 0, 1};  // Z, X, Y as the channels read
  for (int j = 0; j < J; ++j) {
    const Mat3 r = j == 0 ? to_file_axes(quat_matrix(q)) : quat_matrix(q + static_cast<size_t>(j) * 4);
    std::array<double, 3> deg = euler_zxy_degrees(r);
    double angles[3];
    for (int k = 0; k < 3; ++k) angles[k] = decimals6(deg[static_cast<size_t>(k)]) * (M_PI / 180.0);
    store_quat(euler_quat(order, angles, 3), db.rotation(f, j));  // as the BVH reader composes them
    store_vec3(db.skeleton.joints[static_cast<size_t>(j)].offset, db.translation(f, j));
  }
  // Root position: C^T p (file axes) = (p.x, p.z, -p.y).
  const float* p = m.root_offsets.data() + static_cast<size_t>(source) * 3;
  const double file[3] = {static_cast<double>(p[0]), static_cast<double>(p[2]), -static_cast<double>(p[1])};
  double* t = db.translation(f, 0);
  for (int k = 0; k < 3; ++k) t[k] = decimals6(file[k]);
}

}  // namespace

Database library_database(const Library& library, const std::vector<int>& frames, const std::string& name) {
  const LibraryMotion& m = library.motion;
  const Skeleton& s = m.skeleton;
  int roots = 0;
  for (const Joint& j : s.joints) roots += j.parent < 0;
  require(roots == 1, "library skeleton has " + std::to_string(roots) + " root joints");
  if (!in_nesting_order(s)) return rest_database(s, m.fps);  // a rest pose is all BVH nesting can hand over
  std::vector<int> pick = frames;
  if (pick.empty())
    for (int f = 0; f < m.frame_count(); ++f) pick.push_back(f);
  for (int f : pick)
    require(f >= 0 && f < m.frame_count(), "library frame " + std::to_string(f) + " is out of range (the library has " +
                                               std::to_string(m.frame_count()) + " frames)");
  Database db;
  db.skeleton = bvh_skeleton(s);
  db.fps = 1.0 / digits9(1.0 / m.fps);
  db.position_mode = PositionMode::Replace;
  db.resize_frames(static_cast<int>(pick.size()));
  for (size_t i = 0; i < pick.size(); ++i) fill_frame(m, pick[i], static_cast<int>(i), db);
  db.takes.push_back({name, 0, static_cast<int>(pick.size())});
  return db;
}

}  // namespace mp
