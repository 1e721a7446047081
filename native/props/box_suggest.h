#pragma once
// A patch box suggested from the motion alone (the prop is not in the
// BVH), for the artist to check and edit: never used silently. Evidence:
//   * raised supports: still feet well above the take's floor (a box top,
//     a step, playground equipment), clustered into support levels (a step
//     is two levels, each a solid; support_levels.h);
//   * sitting: the pelvis still and low above the feet for a while;
//   * obstacle crossings: feet lifted high while the pelvis travels
//     (hops, jumps, step-overs), with no raised support nearby.
// The returned box stands on the estimated floor.
#include <string>
#include <vector>

#include "library/patch.h"
#include "motion/database.h"
#include "props/prop_box.h"

namespace mp::props {

struct SuggestParams {
  std::string kind = "auto";  // "seat", "box", "obstacle" or "auto" (first evidence found in that order)
  double raised_min = 0.2;    // a still foot this far above the floor is on a prop [m] [> 0]
  double lift_min = 0.25;     // a foot lifted this far above the floor while travelling crosses something [m] [> 0]
  double sit_ratio = 0.65;    // sitting: pelvis above the lower foot < this x its walking height [0..1]
  double sit_time = 1.0;      // ... for at least this long [s] [> 0]
  double seat_below_pelvis = 0.12;  // seat surface below the pelvis joint when seated [m] [>= 0]
  // Where a joint passed lower than this fraction of a seat's / an
  // obstacle's height, that part is not the prop (solid_carving.h) [0..1].
  double seat_lowest = 0.75;
  double obstacle_lowest = 0.5;
};

struct Evidence {
  std::string what;          // "raised support", "sitting", "obstacle crossing"
  int first = 0, last = 0;   // frames in the take (0 = the take's first frame)
  double x = 0, y = 0;       // ground frame [m]
  double height = 0;         // above the take's floor [m]
};

struct BoxSuggestion {
  std::string kind;          // what the evidence says
  PropBox box;               // the prop's bounding box (kind box: of the solids)
  // The prop's solids in the box frame (prop_box.h; z from the box bottom,
  // lowest first), carved out of the space the take's body passed through
  // (solid_carving.h): kind box one or more per support level (a step has
  // two levels), seat and obstacle one.
  std::vector<Patch::Solid> solids;
  std::vector<double> levels;  // each solid's top above the floor [m]
  double worst_depth = 0;      // deepest joint of the take inside the solids [m]
  double floor_z = 0;        // estimated floor height of the take [m]
  std::vector<Evidence> evidence;
  std::string notes;         // how the box was derived, in words
};

// Throws mp::Error when the take shows none of the evidence asked for.
BoxSuggestion suggest_box(const Database& db, int take, const SuggestParams& params = {});

}  // namespace mp::props
