#pragma once
// Tile kinds from one omni tile by removing connections (docs/technique.md,
// tiles step 5). For an open-side mask m (bit s = side s open: straight, corner,
// T-junction, dead-end, omni), a connection is valid in m when its entry and
// its exit both lie on open sides. Mask m is complete when every entry on an
// open side keeps at least one valid connection. The entries are the same for
// every mask, so neighbouring tiles of different kinds still match.
#include <cstdint>

#include "library/patch.h"

namespace mp {

// Fills Connection::valid_masks and Patch::complete_masks (bit 0, the closed
// tile, is never set: nothing can enter it).
void assign_tile_kinds(Patch& tile);

// Whether mask m is complete for `tile` (independent of the stored bits).
bool mask_is_complete(const Patch& tile, int mask);

}  // namespace mp
