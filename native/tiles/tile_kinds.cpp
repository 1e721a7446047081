#include "tiles/tile_kinds.h"

#include <vector>

namespace mp {

namespace {
inline bool open(int mask, Side s) { return (mask >> static_cast<int>(s)) & 1; }
}  // namespace

bool mask_is_complete(const Patch& tile, int mask) {
  if (mask <= 0 || mask > 15) return false;
  std::vector<char> ok(tile.entries.size(), 0);
  for (const Connection& c : tile.connections)
    if (open(mask, tile.entries[c.entry].side) && open(mask, tile.exits[c.exit].side)) ok[c.entry] = 1;
  int on_open_sides = 0;
  for (size_t e = 0; e < tile.entries.size(); ++e) {
    if (!open(mask, tile.entries[e].side)) continue;
    if (!ok[e]) return false;
    ++on_open_sides;
  }
  return on_open_sides > 0;  // an empty tile is complete for nothing
}

void assign_tile_kinds(Patch& tile) {
  for (Connection& c : tile.connections) {
    std::uint16_t bits = 0;
    for (int m = 1; m < 16; ++m)
      if (open(m, tile.entries[c.entry].side) && open(m, tile.exits[c.exit].side))
        bits = static_cast<std::uint16_t>(bits | (1u << m));
    c.valid_masks = bits;
  }
  tile.complete_masks = 0;
  for (int m = 1; m < 16; ++m)
    if (mask_is_complete(tile, m)) tile.complete_masks = static_cast<std::uint16_t>(tile.complete_masks | (1u << m));
}

}  // namespace mp
