#pragma once
// First half of connecting a placed prop patch into the tiled floor
// (TECHNIQUE.md "Connecting patches to tiles"; docs/props.md): the pure
// geometry that runs every time the artist moves the prop.
//   * facing pairs: tile exits near the patch that head towards a patch
//     entry, and patch exits heading towards a tile entry (the candidates
//     for connecting motions);
//   * blocked tile connections: connections of the cells around the patch
//     whose root samples pass through the patch box (they lose those).
// The motion search between the facing pairs needs the floor's source
// frames and similarity index (the tile builder's search generalised to
// arbitrary goal poses) and is not here yet.
#include <vector>

#include "library/patch.h"

namespace mp::props {

// Where the patch frame's origin (the patch box's minimum corner) and X
// axis lie in the world [m, m, rad].
struct PropPlacement {
  double x = 0, y = 0, yaw = 0;
};

// Axis-aligned grid of equal tiles: cell (c, r) covers
// [ox + c size, ox + (c + 1) size] x [oy + r size, ...]. [cols, rows >= 1]
struct TileGrid {
  double size = 1.6;
  double ox = 0, oy = 0;
  int cols = 1, rows = 1;
};

struct PlacementParams {
  double reach = 3.2;        // tile portals farther than this from the patch portal are ignored [m] [> 0]
  double max_turn = 1.5708;  // heading of the pair vs the direction between them [rad] [0, pi]
};

struct FacingPair {
  int cell = -1;             // r * cols + c
  bool into_patch = true;    // tile exit -> patch entry, else patch exit -> tile entry
  int tile_portal = -1, patch_portal = -1;
  float distance = 0, turn = 0;  // [m], [rad]
};

struct PlacementResult {
  std::vector<FacingPair> pairs;
  std::vector<int> blocked_cell, blocked_connection;  // tile connections passing through the patch box
  int cells_touched = 0;
};

PlacementResult place_prop(const Patch& tile, const Patch& prop, const PropPlacement& at, const TileGrid& grid,
                           const PlacementParams& params = {});

}  // namespace mp::props
