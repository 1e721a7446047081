#pragma once
// The frames a library plays as a Database on its own skeleton: the retarget
// target for prop takes built into the library (its knee/elbow twist
// convention is measured on these frames), and a way to look at a library's
// motion with the Database tools (forward kinematics, BVH writing).
#include <string>
#include <vector>

#include "library/patch.h"
#include "motion/database.h"

namespace mp {

// Library frames `frames` (all when empty) as one take named `name`, metres,
// file axes (Y up): joint 0 gets the library's root pose turned from Blender
// axes back to file axes, the other joints their local rotations; every joint
// has Z, X, Y rotation channels, joint 0 X, Y, Z position channels first;
// leaves keep their End Sites (0.05 m up when they have none).
// Values are rounded as the BVH text this hand-over was once made through
// stored them (offsets, End Sites and the frame time to 9 significant
// digits, positions and Euler angles in degrees to 6 decimals), so prop takes
// retarget onto a library's character exactly as they always have.
// A skeleton whose joints are not in nesting order gives its rest pose (one
// frame). Throws mp::Error for a frame out of range or a skeleton without
// exactly one root.
Database library_database(const Library& library, const std::vector<int>& frames = {},
                          const std::string& name = "<library>");

}  // namespace mp
