#pragma once
// Feet respect the prop: at every foot contact the foot stands on the
// surface under it (the floor or the prop's top), and while crossing the
// feet stay out of the prop's solid box. Measured on the played frames of
// a patch's connections, placed (and edited) as the patch plays them.
//
// Heights are measured from each take's prop floor (prop_floors in
// prop_patch.h: the bottom of the take's prop box, where the solids stand
// and where the built patch plays its frames from), the one floor the
// suggestion, the solids, the played patch and this check share; a foot on
// the floor shows its lowest joint's height above the sole as its error. Yaw edits are not applied to the feet (they turn
// the body by at most the edit about the pelvis). A prop may have several
// solids (a step): a still foot over them stands on the top nearest its
// height; depths are against the union (the deepest box a point is in).
#include <string>
#include <vector>

#include "library/patch.h"
#include "motion/database.h"
#include "props/patch_assembly.h"
#include "props/prop_params.h"
#include "tiles/ground_path.h"

namespace mp::props {

struct FootReport {
  int floor_contacts = 0, top_contacts = 0, air_still = 0;  // frames x feet
  double floor_median_cm = 0, floor_p95_cm = 0, floor_max_cm = 0;  // |height - floor|
  double top_median_cm = 0, top_p95_cm = 0, top_max_cm = 0;        // |height - prop top|
  int penetrating = 0;            // frames x foot joints inside a solid by more than 2 cm
  double max_penetration_cm = 0;  // deepest foot joint inside a solid (0 = none deeper than 2 cm)
  double min_clearance_cm = 0;    // lowest foot joint over a footprint, above that solid's top (negative = inside)
  // Every joint (forward kinematics of the played frames) against the solids:
  int joints_inside = 0;          // frames x joints deeper than 2 cm inside a solid
  double worst_joint_depth_cm = 0;  // deepest joint inside a solid (0 = none)
  std::string worst_joint;        // its name
  std::string json() const;
};

// `solids`: the prop's boxes in the patch frame, heights above the floor
// (solid_boxes() of the patch being built); `take_floor`: per Database take,
// the height its patch frame's z = 0 lies at (prop_floors) [m].
FootReport check_feet(const Database& db, const GroundPath& path, const std::vector<ConnSpec>& connections,
                      const std::vector<Patch::Solid>& solids, const std::vector<double>& take_floor,
                      const PropParams& params);

}  // namespace mp::props
