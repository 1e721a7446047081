#pragma once
// The pelvis ground path of every frame: the pelvis projected on the floor
// (Blender axes, ground XY) and its heading (yaw about +Z).
//
// Heading, skeleton-independently: the pelvis carries one fixed body axis,
// `forward_axis` in the pelvis joint's local frame, found from the data as
// the average direction of horizontal travel seen from the pelvis (frames
// moving faster than 0.3 m/s; component along the pelvis' average local up
// removed). The heading of a frame is the yaw of that axis turned into the
// world and projected on the ground. For forward locomotion it is the
// walking direction without the sway of the travel velocity; for any data it
// is one rigid body axis, so it never jumps.
#include <vector>

#include "common/angles.h"  // wrap_angle
#include "motion/database.h"

namespace mp {

struct GroundPath {
  std::vector<double> x, y, yaw;    // per frame [m, m, rad]; yaw unwrapped within each take
  std::vector<double> height;       // pelvis height above z = 0 [m]
  Vec3 forward_axis = Vec3::UnitX();  // pelvis-local forward axis (unit)
  int frame_count() const { return static_cast<int>(x.size()); }
};

// World (Blender axes) pelvis positions and rotations of every frame:
// frames x 3 and frames x 4 (w, x, y, z).
void pelvis_world_poses(const Database& db, std::vector<double>& positions, std::vector<double>& rotations);

// `db` must already be in metres.
GroundPath ground_path(const Database& db);

}  // namespace mp
