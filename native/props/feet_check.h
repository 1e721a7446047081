#pragma once
// Feet respect the prop: at every foot contact the foot stands on the
// surface under it (the floor or the prop's top), and while crossing the
// feet stay out of the prop's solid box. Measured on the played frames of
// a patch's connections, placed (and edited) as the patch plays them.
//
// Heights are measured from each take's own floor level: the median height
// of the feet's lowest joint while still near the floor (joints sit a few
// cm above the sole, and some captures' floors are not at z = 0), so a foot
// on the floor has error 0 by definition of that level and the numbers
// below show its spread. Yaw edits are not applied to the feet (they turn
// the body by at most the edit about the pelvis).
#include <string>
#include <vector>

#include "build/ground_path.h"
#include "motion/database.h"
#include "props/patch_assembly.h"
#include "props/prop_params.h"

namespace mp::props {

// The prop's solid box in the patch frame.
struct Solid {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // footprint [m]
  double height = 0;                      // top above the floor [m]
};

struct FootReport {
  int floor_contacts = 0, top_contacts = 0, air_still = 0;  // frames x feet
  double floor_median_cm = 0, floor_p95_cm = 0, floor_max_cm = 0;  // |height - floor|
  double top_median_cm = 0, top_p95_cm = 0, top_max_cm = 0;        // |height - prop top|
  int penetrating = 0;            // frames x foot joints inside the solid
  double max_penetration_cm = 0;  // deepest foot joint inside the solid (0 = none)
  double min_clearance_cm = 0;    // lowest foot joint over the footprint, above the top (negative = inside)
  std::string json() const;
};

// Floor level per take (see the header comment) [m].
std::vector<double> floor_levels(const Database& db);

FootReport check_feet(const Database& db, const GroundPath& path, const std::vector<ConnSpec>& connections,
                      const Solid& solid, const PropParams& params);

}  // namespace mp::props
