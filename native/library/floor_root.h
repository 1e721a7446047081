#pragma once
// Root motion for floor-reference roots. Some skeletons put a reference
// joint above the pelvis at the top of the hierarchy (Bandai Namco
// joint_Root, iClone RL_BoneRoot): joint 0 is not the pelvis and stays near
// the floor while the pelvis walks away from it. Played as captured, the
// crowd's joint 0 would carry the capture's reference wherever each clip put
// it. Instead, as game engines expect of a root bone, joint 0 follows the
// character: it stands under the pelvis (the rest chain from joint 0 to the
// pelvis kept vertical, so it is exactly below the pelvis, at the pelvis
// height minus the rest pelvis height) and turns with the heading; the body
// (the pelvis and everything below it) is unchanged, the first chain joint
// takes up the difference in its local rotation.
//
// Detected from the data, not by name: joint 0 is not the pelvis and its
// median height over the library motion is below a quarter of the pelvis'
// median height.
#include <vector>

#include "library/patch.h"
#include "motion/quatf.h"

namespace mp {

struct FloorRoot {
  bool active = false;
  // Per library frame: the source take's pelvis heading smoothed (zero-phase
  // in source time) minus the frame's pelvis heading [rad]. Joint 0 turns by
  // pelvis heading + this, so it follows the travel direction without the
  // pelvis' yaw sway of every stride (heading_corrections below).
  std::vector<float> heading_offset;
  std::vector<int> chain;   // joints below joint 0 down to the pelvis (inclusive), top-down
  rt::Q4 rest;              // joint 0 world rotation at heading 0: rest chain vertical, file +Z along +X
  rt::V3 forward{1, 0, 0};  // pelvis-local axis whose ground projection is the heading
};

// `offsets`: the skeleton's rest offsets [m] (MeasureSetup::offsets).
FloorRoot detect_floor_root(const LibraryMotion& motion, const std::vector<rt::V3>& offsets);

// Gaussian sigma [s] of the heading smoothing: attenuates the stride-rate
// (about 1 Hz) yaw sway of the pelvis to ~10 % while a turn's heading error
// stays a few degrees.
constexpr double kHeadingSmoothingSeconds = 0.35;

// FloorRoot::heading_offset for every frame of lib.motion. The source
// heading's frame-to-frame steps are read from the patches' samples (the
// pelvis heading of each played frame) wherever a connection plays frame f
// then f + 1; runs of such steps are smoothed by a Gaussian-weighted local
// line (zero-phase inside a run, no lag at its ends). Frames in no run get 0.
std::vector<float> heading_corrections(const Library& lib, double sigma_seconds = kHeadingSmoothingSeconds);

// Joint 0's pose for the blended pelvis world pose: writes joint 0's world
// rotation into out[0..3], the first chain joint's new local rotation into
// its slot of `out` (J x 4, other slots: local rotations as played), and
// returns joint 0's world position.
// `heading_offset` [rad] is added to the pelvis heading (the played frame's
// FloorRoot::heading_offset, as blended).
rt::V3 place_floor_root(const FloorRoot& root, const std::vector<rt::V3>& offsets, rt::Q4 pelvis_rot,
                        rt::V3 pelvis_pos, float heading_offset, float* out);

}  // namespace mp
