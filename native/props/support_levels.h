#pragma once
// A box or step proposed from where the feet stood: the support levels
// (heights where still feet rest above the floor, each a box top; a step
// is two levels) and their footprints, in a frame aligned with the
// direction of travel over the prop averaged over every crossing of the
// take. Each level's footprint is carved out of the space the motion left
// free (solid_carving.h): where a joint of the take passed lower than the
// level, the ground stays free and the level is split into several boxes
// around it, so no joint goes into the solids (beyond `keep_out`) and the
// boxes keep the level's height. Used by suggest_box (box_suggest.h).
#include <string>
#include <vector>

#include "library/patch.h"
#include "motion/database.h"
#include "props/body_tracks.h"
#include "props/prop_box.h"

namespace mp::props {

// One frame of a still foot above the floor (ground frame, height above the floor).
struct SupportFrame {
  int frame = 0;
  int side = 0;  // which foot (BodyTracks::foot_joints)
  double x = 0, y = 0, height = 0;  // its lowest joint
};

struct LevelParams {
  double level_gap = 0.06;     // heights further apart than this are separate levels [m]
  double min_level_time = 0.2; // a level needs still feet on it for this long in total [s]
  double link = 1.0;           // supports closer than this in the plane belong to one prop [m]
  double foot_margin = 0.08;   // footprint = every joint of the still feet grown by this (heel and sole beyond the joints) [m]
  double visit_gap = 1.5;      // supports closer in time than this are one crossing [s]
  double keep_out = 0.015;     // no joint deeper than this inside a solid [m]
  double fill_gap = 1.0;       // footprints on one level closer than this are one top (the gap between footsteps is filled) [m]
};

struct LevelSolids {
  PropBox box;                        // bounding box of the solids, standing on the floor
  std::vector<Patch::Solid> solids;   // in the box frame (prop_box.h), z from the floor; lowest level first
  std::vector<double> levels;         // top of each solid above the floor [m]
  int support_levels = 0;             // heights the still feet rested at
  int crossings = 0;                  // visits of the prop the direction was averaged over
  int left_out = 0;                   // support frames away from the prop (other equipment)
  int support_frames = 0;             // still-foot frames on the prop
  int standing = 0;                   // ... of them over a solid, within 3 cm of its top
  int lowered = 0;                    // levels with no room at their height (solids lower than the feet)
  double worst_depth = 0;             // deepest joint inside a solid [m]
  std::string notes;
};

// `world`: forward_kinematics_all(db, true) of the whole database; frames
// [first, first + count) are the take. Throws mp::Error when no level has
// enough support or shrinking leaves no solid.
LevelSolids solids_from_supports(const Database& db, const BodyTracks& tracks, const std::vector<double>& world,
                                 int first, int count, double floor, const std::vector<SupportFrame>& supports,
                                 const LevelParams& params = {});

// Depth of a point inside a box (distance to the nearest side face or the
// top; the bottom stands on the floor), <= 0 outside.
double depth_in(const Patch::Solid& b, double x, double y, double z);

}  // namespace mp::props
