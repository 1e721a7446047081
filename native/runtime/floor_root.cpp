#include "runtime/floor_root.h"

#include <algorithm>
#include <cmath>

namespace mp {

using rt::Q4;
using rt::V3;

namespace {

V3 cross(V3 a, V3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
V3 unit(V3 v, V3 fallback) {
  const float n = rt::length(v);
  return n > 1e-6f ? v * (1.0f / n) : fallback;
}

// The rotation whose rows are the orthonormal right-handed basis (a, b, c):
// it takes a to +X, b to +Y, c to +Z.
Q4 quat_from_rows(V3 a, V3 b, V3 c) {
  const float m[3][3] = {{a.x, a.y, a.z}, {b.x, b.y, b.z}, {c.x, c.y, c.z}};
  const float tr = m[0][0] + m[1][1] + m[2][2];
  Q4 q;
  if (tr > 0) {
    const float s = 2 * std::sqrt(tr + 1);
    q = {0.25f * s, (m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s};
  } else if (m[0][0] > m[1][1] && m[0][0] > m[2][2]) {
    const float s = 2 * std::sqrt(1 + m[0][0] - m[1][1] - m[2][2]);
    q = {(m[2][1] - m[1][2]) / s, 0.25f * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s};
  } else if (m[1][1] > m[2][2]) {
    const float s = 2 * std::sqrt(1 + m[1][1] - m[0][0] - m[2][2]);
    q = {(m[0][2] - m[2][0]) / s, (m[0][1] + m[1][0]) / s, 0.25f * s, (m[1][2] + m[2][1]) / s};
  } else {
    const float s = 2 * std::sqrt(1 + m[2][2] - m[0][0] - m[1][1]);
    q = {(m[1][0] - m[0][1]) / s, (m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, 0.25f * s};
  }
  return rt::normalized(q);
}

// Chain rotation C (joint 0 frame -> pelvis frame) and the pelvis position d
// in joint 0's frame, from the local rotations q (J x 4).
void chain_pose(const std::vector<int>& chain, const std::vector<V3>& offsets, const float* q, Q4& C, V3& d) {
  C = Q4{};
  d = V3{};
  for (int j : chain) {
    d = d + rt::rotate(C, offsets[static_cast<size_t>(j)]);
    C = rt::mul(C, rt::load_q(q + 4 * j));
  }
}

float median(std::vector<float> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

FloorRoot detect_floor_root(const LibraryMotion& motion, const std::vector<V3>& offsets) {
  FloorRoot r;
  const int pelvis = motion.skeleton.pelvis();
  const int frames = motion.frame_count(), J = motion.skeleton.size();
  if (pelvis <= 0 || frames == 0 || offsets.size() != static_cast<size_t>(J)) return r;
  for (int j = pelvis; j > 0; j = motion.skeleton.joints[static_cast<size_t>(j)].parent) r.chain.insert(r.chain.begin(), j);
  const int stride = std::max(1, frames / 20000);
  std::vector<float> root_height, pelvis_height;
  V3 fwd{}, up{};
  for (int f = 0; f < frames; f += stride) {
    const float* q = &motion.rotations[static_cast<size_t>(f) * static_cast<size_t>(J) * 4];
    Q4 C;
    V3 d;
    chain_pose(r.chain, offsets, q, C, d);
    const Q4 r0 = rt::load_q(q);  // relative to the pelvis ground frame: heading along +X
    const V3 p0 = rt::load_v(&motion.root_offsets[static_cast<size_t>(f) * 3]);
    const Q4 inv = rt::conj(rt::mul(r0, C));
    root_height.push_back(p0.z);
    pelvis_height.push_back((p0 + rt::rotate(r0, d)).z);
    fwd = fwd + rt::rotate(inv, V3{1, 0, 0});
    up = up + rt::rotate(inv, V3{0, 0, 1});
  }
  const float hp = median(pelvis_height);
  r.active = hp > 0 && median(root_height) < 0.25f * hp;
  const V3 u_pelvis = unit(up, V3{0, 1, 0});
  r.forward = unit(fwd - u_pelvis * rt::dot(fwd, u_pelvis), V3{0, 0, 1});
  // Rest: the rest chain (joint 0 -> pelvis, identity rotations) points up,
  // the heading axis (as seen in joint 0's frame at rest) along +X.
  V3 rest_chain{};
  for (int j : r.chain) rest_chain = rest_chain + offsets[static_cast<size_t>(j)];
  const V3 u = unit(rest_chain, V3{0, 1, 0});
  const V3 f = unit(r.forward - u * rt::dot(r.forward, u), unit(cross(V3{0, 1, 0}, u), V3{0, 0, 1}));
  r.rest = quat_from_rows(f, cross(u, f), u);
  return r;
}

V3 place_floor_root(const FloorRoot& root, const std::vector<V3>& offsets, Q4 pelvis_rot, V3 pelvis_pos, float* out) {
  const V3 v = rt::rotate(pelvis_rot, root.forward);
  const float heading = std::atan2(v.y, v.x);
  const Q4 r0 = rt::normalized(rt::mul(rt::yaw_q(heading), root.rest));
  // Rotations of the chain below its first joint, then the first joint's
  // local rotation that keeps the pelvis: r0 * q1 * rest_of_chain = pelvis_rot.
  Q4 below{};
  for (size_t i = 1; i < root.chain.size(); ++i) below = rt::mul(below, rt::load_q(out + 4 * root.chain[i]));
  const Q4 q1 = rt::normalized(rt::mul(rt::mul(rt::conj(r0), pelvis_rot), rt::conj(below)));
  rt::store_q(q1, out + 4 * root.chain.front());
  Q4 C;
  V3 d;
  chain_pose(root.chain, offsets, out, C, d);
  rt::store_q(r0, out);
  return pelvis_pos - rt::rotate(r0, d);
}

}  // namespace mp
