#pragma once
// Non-extensible prop patches (seat, box, obstacle): docs/technique.md "Prop
// patches". Entries and exits where the pelvis ground path crosses the
// box's side faces; every stay inside the box (an entry to the next exit)
// is one connection. Several takes (each with the box where the prop stood
// in that take) build one patch; similar entries and exits are merged.
//
// Completeness: every entry leads to an exit and every exit is reached by
// construction of the stays; stays that cannot be completed are removed
// and reported (take starts/ends inside, grazes). The patch frame is the
// box frame (prop_box.h); RootSample yaw and Portal heading are the pelvis
// heading of tiles/ground_path.h's definition.
#include <string>
#include <vector>

#include "library/patch.h"
#include "motion/database.h"
#include "props/crossings.h"
#include "props/feet_check.h"
#include "props/prop_box.h"
#include "props/prop_params.h"

namespace mp::props {

// One take of the prop with the box where the prop stood in it.
struct PropSource {
  int take = 0;  // Database::takes index
  PropBox box;
  // The prop's solids in the box frame (prop_box.h: origin at the box's
  // minimum corner, z from its bottom), e.g. a step's two levels from
  // suggest_box; each inside the box. Empty: the box itself is the solid.
  std::vector<Patch::Solid> solids;
};

// The one floor of a prop take: the bottom of its prop box (cz - sz / 2,
// where suggest_box puts the take's floor), per Database take (0 for takes
// no source names) [m]. The patch frame's z = 0, the solids' bottom, the
// feet check and the played frames (assemble_library) all measure from it.
std::vector<double> prop_floors(const Database& db, const std::vector<PropSource>& sources);

// Throws mp::Error naming `what` when a solid is not finite, empty or not
// inside a box of size (sx, sy, sz) (1 cm tolerance).
void validate_solids(const std::vector<Patch::Solid>& solids, const PropBox& box, const std::string& what);

struct PropBuildReport {
  int crossings = 0;             // side-face crossings found (all sources)
  int stays = 0;                 // complete stays (= connections before merging)
  int merged_entries = 0, merged_exits = 0;  // portals folded into others
  std::vector<RemovedSegment> removed;
  FootReport feet;               // feet against the floor and the prop (feet_check.h)
  std::string json;              // the same, and parameters, as JSON (Library::build_info)
};

struct PropBuild {
  Library library;  // one Patch (kind Prop) and the frames it plays
  PropBuildReport report;
};

// `db` in metres at the library frame rate (30 fps for the tile libraries).
// Throws mp::Error when a box is invalid, the boxes of the sources differ
// in size, a box is never crossed (naming the path's closest approach), or
// no complete stay remains (with the reasons).
PropBuild build_prop_patch(const Database& db, const std::vector<PropSource>& sources, const PropParams& params);

}  // namespace mp::props
