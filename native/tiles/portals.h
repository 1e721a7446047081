#pragma once
// Entries and exits from grid-line crossings (docs/technique.md, tiles step 2).
//
// A grid of tile-sized cells is laid over every take's pelvis ground path
// (once per grid offset); at each crossing of a grid line the cell left gets
// an exit and the cell entered an entry, both folded onto one tile. The
// crossing moment is interpolated between the two frames around it; the
// stored pose is the nearest frame. Exit i and entry i always come from the
// same crossing (partners), also after the symmetric copies.
#include <vector>

#include "library/patch.h"
#include "motion/database.h"
#include "tiles/ground_path.h"
#include "tiles/tile_params.h"

namespace mp {

// A portal while building: tile-frame position, heading, and source frame.
struct PortalSeed {
  Side side = Side::South;
  double x = 0, y = 0;    // on the tile boundary [m]
  double heading = 0;     // pelvis heading at the crossing [rad], in (-pi, pi]
  int frame = -1;         // source frame nearest the crossing
  double time = 0;        // crossing time as a fractional source frame
  int rotation = 0;       // symmetric copy: turned by rotation * 90 degrees
};

struct PortalSet {
  std::vector<PortalSeed> entries, exits;  // exits[i] is the partner of entries[i]
  int base_count = 0;     // crossings before symmetric copies (copies follow, rotation-major)
};

// Crossings of all takes for every grid offset.
PortalSet find_crossings(const Database& db, const GroundPath& path, const TileParams& params);

// Append the copies rotated by 90, 180, 270 degrees about the tile centre:
// portal r * base_count + i is portal i turned by r quarter turns.
void add_symmetric_copies(PortalSet& set, double size);

// A point and heading turned by `quarter_turns` * 90 degrees about the centre
// of a tile of side `size`.
void rotate_in_tile(double size, int quarter_turns, double& x, double& y, double& heading);
Side rotate_side(Side s, int quarter_turns);

}  // namespace mp
