#pragma once
// Joint positions of every LibraryMotion frame in its pelvis ground frame
// (forward kinematics from the root offset with the skeleton's rest
// offsets), for connect_prop's positions pose metric and whole-body test
// (connect.h). Computing them reads the whole motion (~20 ms for the Bandai
// walk library), so callers keep the table in a ConnectCache
// (props/connect_cache.h) between calls.
#include <cstddef>
#include <vector>

#include "library/patch.h"

namespace mp::props {

struct FramePositions {
  int frames = 0, joints = 0;
  std::vector<float> xyz;  // frames x joints x 3 [m]
  // Per frame: the largest horizontal distance of any joint from the pelvis
  // ground point [m] (a frame placed farther than this from a solid cannot
  // touch it).
  std::vector<float> reach;
  // Per frame: the bounds of its joints (min x, min y, min z, max x, max y,
  // max z) in the pelvis ground frame [m], a cheaper test than every joint.
  std::vector<float> bounds;
  // Joints ordered by their mean height over all frames, lowest first (the
  // feet), so clearance tests meet the likeliest offender first.
  std::vector<int> low_first;
  size_t bytes() const;
  const float* frame(int f) const { return xyz.data() + static_cast<size_t>(f) * static_cast<size_t>(joints) * 3; }
};

FramePositions compute_frame_positions(const LibraryMotion& m);

}  // namespace mp::props
