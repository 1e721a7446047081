#pragma once
// The pelvis ground path that prop patches use: the tile builder's
// definition (build/ground_path.h: position of the pelvis on the ground,
// heading = yaw of one pelvis-local forward axis learnt from the travel
// direction), taken on props::locomotion_joint() instead of
// Skeleton::pelvis(). The two agree on every skeleton except iClone CC,
// where Skeleton::pelvis() lands on a calf; there only this one is right.
// Same definition => prop portals and tile portals compare directly.
#include "build/ground_path.h"
#include "motion/database.h"

namespace mp::props {

// `db` in metres. Positions come from FK of the locomotion joint in
// Blender axes; yaw is unwrapped within each take.
GroundPath prop_ground_path(const Database& db);

}  // namespace mp::props
