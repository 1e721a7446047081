#pragma once
// Parameters of the prop-patch builders (seat, box, obstacle, extensible
// rows). Every tunable has its unit and limits; validate_prop_params()
// checks them.
#include <string>

#include "similarity/similarity.h"
#include "tiles/tile_params.h"

namespace mp::props {

struct PropParams {
  std::string name = "prop";         // Patch::name
  std::string motion_type = "prop";  // Patch::motion_type ("sit", "climb", "hop", ...)
  // A stay inside the box shorter than this is a graze of a corner, not an
  // interaction, and is dropped [frames] [>= 1].
  int min_inside_frames = 3;
  // The patch box is the prop box grown by this on every side face: the
  // room the interaction needs around the prop (the run-up of a hop, the
  // turn before sitting). Entries and exits lie on the grown box; the prop
  // itself stays centred in it (build_info records both) [m] [>= 0, <= 5].
  double margin = 0.4;
  // Merging of entries (and, separately, exits) of several takes or visits:
  // two portals on the same face merge when their crossing points are
  // closer than merge_distance [m] [>= 0], their headings differ by less
  // than merge_heading [rad] [>= 0] and their poses are closer than
  // merge_pose [weighted rad, similarity.h's unit] [>= 0]. 0 disables.
  // A merged connection is bent (linear edit, largest at the merged end)
  // onto the kept portal.
  double merge_distance = 0.15;
  double merge_heading = 0.26;  // ~15 degrees
  double merge_pose = 0.12;
  // Pose distance used for merging and for matching poses (similarity.h).
  SimilarityParams similarity;
  // Feet checks: a still foot within this height of the surface below it is
  // a contact [m] [> 0]; feet within this margin of the box footprint stand
  // on its top when higher than half the box [m] [>= 0].
  double contact_band = 0.12;
  double footprint_margin = 0.05;
};

// The extensible row (docs/technique.md "Prop patches"): cells of
// `spacing` along the box's X axis, one obstacle per cell at its centre.
struct RowParams {
  PropParams prop;
  // Period of the row along its axis [m] [> 0, <= 20]. Used when the data
  // shows only one obstacle per take (the period cannot be measured).
  double spacing = 2.0;
  // Width of the row across its axis [m] [> 0].
  double width = 1.2;
  // Connection search for the partner entries (the tile machinery's linear
  // edit model and tolerances, tiles/tile_params.h).
  TileParams edit;
  // Start frames tried around each crossing's entry frame [frames] [>= 0].
  int start_window = 12;
  // Pose threshold for a partner entry's start frame and for the end frame
  // against the exit it is bent onto [weighted rad, similarity.h] [> 0].
  // Looser than the tile default (0.15): a row has a handful of captured
  // crossings, and the walk after one hop must match the walk before the
  // next; with the two SFU takes 0.35 finds one chainable crossing at 2 m
  // spacing, 0.5 finds two per direction (see docs/props.md).
  double pose_threshold = 0.5;
  // The placed, edited pelvis must pass the obstacle's centre line within
  // this distance of the cell centre, so the take-off and landing stay where
  // they were captured relative to the obstacle [m] [> 0].
  double over_tolerance = 0.12;
  // Transitions (motion-graph jumps) from the walk after an exit into a
  // captured approach need frames closer than this [weighted rad] [> 0].
  double jump_threshold = 0.3;
};

void validate_prop_params(const PropParams& p);
void validate_row_params(const RowParams& p);

}  // namespace mp::props
