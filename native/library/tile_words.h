#pragma once
// Tile sides, open-side masks and tile kinds in words, for messages a user
// reads (build reports, layout errors): "open to the east and north",
// "corner east-north", never mask numbers or bits. Sides as patch.h's Side;
// mask bit s = side s open.
#include <string>

#include "library/patch.h"

namespace mp {

// "south", "east", "north", "west" (Blender -Y, +X, +Y, -X edges of the cell).
const char* side_word(Side s);

// "the south, east and north sides"; "no side" for 0.
std::string sides_words(int mask);

// The kind of a cell with these open sides: "omni (all four sides open)",
// "straight south-north", "corner east-north", "T without west",
// "dead end open to the south", "closed (no side open)".
std::string kind_words(int mask);

// Why `tile` cannot serve a cell with open sides `mask` (empty when it
// can): per open side, how many entries from there have no connection
// leaving through an open side, and which turn they would need.
std::string missing_ways(const Patch& tile, int mask);

}  // namespace mp
