#pragma once
// Joint positions of every LibraryMotion frame in its pelvis ground frame
// (forward kinematics from the root offset with the skeleton's rest
// offsets), for connect_prop's positions pose metric (connect.h). Computing
// them reads the whole motion (~20 ms for the Bandai walk library), so the
// table is kept between calls in a one-entry process-wide cache, recognised
// by the motion's arrays and a fingerprint of their contents
// (clear_frame_positions_cache() after editing a motion in place).
#include <memory>
#include <vector>

#include "library/patch.h"

namespace mp::props {

struct FramePositions {
  int frames = 0, joints = 0;
  std::vector<float> xyz;  // frames x joints x 3 [m]
  const float* frame(int f) const { return xyz.data() + static_cast<size_t>(f) * static_cast<size_t>(joints) * 3; }
};

FramePositions compute_frame_positions(const LibraryMotion& m);
std::shared_ptr<const FramePositions> frame_positions(const LibraryMotion& m);
void clear_frame_positions_cache();

}  // namespace mp::props
