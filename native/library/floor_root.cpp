#include "library/floor_root.h"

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

namespace {

double wrap(double a) { return std::remainder(a, 2.0 * 3.14159265358979323846); }

// Mean heading step from frame f to f + 1 over every connection that plays
// both in a row (NaN where none does).
std::vector<double> heading_steps(const Library& lib, int frames) {
  std::vector<double> sum(static_cast<size_t>(frames), 0.0);
  std::vector<int> count(static_cast<size_t>(frames), 0);
  for (const Patch& p : lib.patches)
    for (const Connection& c : p.connections) {
      const std::int64_t first = c.first_sample, end = first + c.sample_count;
      if (first < 0 || end > static_cast<std::int64_t>(p.samples.size())) continue;
      for (std::int64_t i = first; i + 1 < end; ++i) {
        const RootSample& a = p.samples[static_cast<size_t>(i)];
        const RootSample& b = p.samples[static_cast<size_t>(i + 1)];
        if (a.frame < 0 || a.frame + 1 >= frames || b.frame != a.frame + 1) continue;
        sum[static_cast<size_t>(a.frame)] += wrap(static_cast<double>(b.yaw) - a.yaw);
        ++count[static_cast<size_t>(a.frame)];
      }
    }
  for (size_t f = 0; f < sum.size(); ++f) sum[f] = count[f] ? sum[f] / count[f] : std::nan("");
  return sum;
}

// Gaussian-weighted local line through h[a..b) evaluated at every frame.
void smooth_run(const std::vector<double>& h, int a, int b, double sigma, std::vector<float>& out) {
  const int reach = static_cast<int>(std::ceil(3 * sigma));
  for (int f = a; f < b; ++f) {
    double s0 = 0, s1 = 0, s2 = 0, t0 = 0, t1 = 0;
    for (int g = std::max(a, f - reach); g < std::min(b, f + reach + 1); ++g) {
      const double u = g - f, w = std::exp(-0.5 * u * u / (sigma * sigma));
      s0 += w, s1 += w * u, s2 += w * u * u, t0 += w * h[static_cast<size_t>(g)], t1 += w * u * h[static_cast<size_t>(g)];
    }
    const double det = s0 * s2 - s1 * s1;
    const double at_f = det > 1e-12 * s0 * s0 ? (t0 * s2 - t1 * s1) / det : t0 / s0;
    out[static_cast<size_t>(f)] = static_cast<float>(at_f - h[static_cast<size_t>(f)]);
  }
}

}  // namespace

std::vector<float> heading_corrections(const Library& lib, double sigma_seconds) {
  const int frames = lib.motion.frame_count();
  std::vector<float> out(static_cast<size_t>(frames), 0.0f);
  const double sigma = std::max(1e-3, sigma_seconds * lib.motion.fps);  // frames
  const std::vector<double> step = heading_steps(lib, frames);
  std::vector<double> h(static_cast<size_t>(frames), 0.0);  // unwrapped heading within each run
  int start = 0;
  for (int f = 0; f < frames; ++f) {
    const bool linked = f + 1 < frames && !std::isnan(step[static_cast<size_t>(f)]);
    if (linked) {
      h[static_cast<size_t>(f) + 1] = h[static_cast<size_t>(f)] + step[static_cast<size_t>(f)];
      continue;
    }
    smooth_run(h, start, f + 1, sigma, out);
    start = f + 1;
  }
  return out;
}

V3 place_floor_root(const FloorRoot& root, const std::vector<V3>& offsets, Q4 pelvis_rot, V3 pelvis_pos,
                    float heading_offset, float* out) {
  const V3 v = rt::rotate(pelvis_rot, root.forward);
  const float heading = std::atan2(v.y, v.x) + heading_offset;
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
