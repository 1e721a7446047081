#include "props/frame_positions.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>

#include "motion/quat.h"

namespace mp::props {

FramePositions compute_frame_positions(const LibraryMotion& m) {
  FramePositions out;
  const Skeleton& sk = m.skeleton;
  out.frames = m.frame_count();
  out.joints = sk.size();
  const size_t J = static_cast<size_t>(out.joints);
  out.xyz.resize(static_cast<size_t>(out.frames) * J * 3);
  std::vector<Quat> rot(J);
  std::vector<Vec3> pos(J);
  std::vector<double> height(J, 0.0);
  out.reach.assign(static_cast<size_t>(out.frames), 0.f);
  out.bounds.assign(static_cast<size_t>(out.frames) * 6, 0.f);
  for (int f = 0; f < out.frames; ++f) {
    double reach2 = 0;
    const float* q = m.rotations.data() + static_cast<size_t>(f) * J * 4;
    for (size_t j = 0; j < J; ++j) {
      const Quat local = Quat(q[4 * j], q[4 * j + 1], q[4 * j + 2], q[4 * j + 3]).normalized();
      const int parent = sk.joints[j].parent;
      if (parent < 0) {
        const float* o = m.root_offsets.data() + static_cast<size_t>(f) * 3;
        pos[j] = Vec3(o[0], o[1], o[2]);
        rot[j] = local;
      } else {
        const size_t p = static_cast<size_t>(parent);
        pos[j] = pos[p] + rot[p] * sk.joints[j].offset;
        rot[j] = rot[p] * local;
      }
      float* x = out.xyz.data() + (static_cast<size_t>(f) * J + j) * 3;
      x[0] = static_cast<float>(pos[j].x());
      x[1] = static_cast<float>(pos[j].y());
      x[2] = static_cast<float>(pos[j].z());
      reach2 = std::max(reach2, pos[j].x() * pos[j].x() + pos[j].y() * pos[j].y());
      height[j] += pos[j].z();
    }
    out.reach[static_cast<size_t>(f)] = static_cast<float>(std::sqrt(reach2));
    float* b = out.bounds.data() + static_cast<size_t>(f) * 6;
    for (int k = 0; k < 3; ++k) {
      b[k] = 1e30f;
      b[k + 3] = -1e30f;
    }
    for (size_t j = 0; j < J; ++j)
      for (int k = 0; k < 3; ++k) {
        const float v = out.xyz[(static_cast<size_t>(f) * J + j) * 3 + static_cast<size_t>(k)];
        b[k] = std::min(b[k], v);
        b[k + 3] = std::max(b[k + 3], v);
      }
  }
  out.low_first.resize(J);
  std::iota(out.low_first.begin(), out.low_first.end(), 0);
  std::stable_sort(out.low_first.begin(), out.low_first.end(),
                   [&](int a, int b) { return height[static_cast<size_t>(a)] < height[static_cast<size_t>(b)]; });
  return out;
}

size_t FramePositions::bytes() const {
  return (xyz.size() + reach.size() + bounds.size()) * sizeof(float) + low_first.size() * sizeof(int);
}

}  // namespace mp::props
