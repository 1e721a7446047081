#pragma once
// Transition tiles (docs/tiles.md, "Transition tiles"): a square tile that
// joins two tile types of one library. One type's entries and exits lie on
// one side, the other type's on the opposite side (copies of the two tiles'
// own portals there, so a neighbouring cell of either type meets them
// exactly); every connection plays a straight segment of the type it enters
// from and switches into a straight segment of the other type, the root
// path blended into the second segment before the switch and the switch
// frame pair chosen by pose similarity over a few frames (which aligns the
// gait phase). Built once per orientation (the first type on the south,
// east, north or west side). Frames are the library's own: nothing is added
// to the motion.
#include <string>
#include <vector>

#include "library/patch.h"

namespace mp {

struct TransitionParams {
  double blend_seconds = 0.4;         // root path blend before the switch [s] [> 0, <= 10]
  double max_position_edit = 0.1;     // largest offset blended in at the switch [m] [>= 0]
  double max_heading_edit = 0.35;     // largest turn blended in at the switch [rad] [>= 0]
  double inside_tolerance = 0.05;     // edited path may leave the tile by this much [m] [>= 0]
  double switch_begin = 0.2;          // switch no earlier than this fraction of the way across [0, 1)
  double switch_end = 0.8;            // nor later than this one (switch_begin, 1]
  double phase_window = 1.0 / 15.0;   // poses compared around a switch, the gait phase [s] [0, 1]
  int max_connections_per_entry = 8;  // cheapest kept per entry [1, 1000]
};

struct TransitionBuild {
  std::vector<Patch> patches;  // one per orientation: "<a>><b>@<side of a>" (south, east, north, west)
  std::string report;          // JSON: per orientation, what was kept and how good the switches are
};

// The four transition patches between tile types `a` and `b` (patch names)
// of `lib`. Throws mp::Error (naming the tile) when either is not a tile of
// lib, they are the same tile, their sizes differ, or some direction (a into
// b, b into a) of some orientation finds no connection; lib is not changed.
TransitionBuild build_transition(const Library& lib, const std::string& a, const std::string& b,
                                 const TransitionParams& params);

// `lib` with the transition patches added: a patch of the same name is
// replaced in its place (so layouts' patch indices stay), others appended.
Library with_transitions(const Library& lib, const TransitionBuild& build);

// Checks params (ranges above); throws mp::Error naming the field.
void validate_transition_params(const TransitionParams& params);

}  // namespace mp
