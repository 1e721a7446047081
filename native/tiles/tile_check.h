#pragma once
// Checks of a built tile, reading only the library (what the runtime sees):
// completeness (docs/technique.md, tiles step 4) and a random walk over an unbounded
// plane of copies of the tile.
#include <cstdint>
#include <vector>

#include "library/patch.h"

namespace mp {

struct TileCheck {
  int entries = 0, exits = 0, connections = 0;
  bool lanes = false;                 // a lane tile: every connection goes straight on or back
  bool lane_back = false;             // ... and some turn back (then every entry must)
  bool turns = false;                 // a turn tile: no connection turns back (entries need the other three sides)
  int entries_missing_a_side = 0;     // omni rule (lanes: straight on and back) broken (must be 0)
  int exits_without_partner = 0;      // must be 0
  int partner_mismatches = 0;         // partner not on the opposite side at the same point (must be 0)
  int components = 0;                 // strongly connected components of the entry/exit graph
  int expected_components = 1;        // 1; lanes: one per axis with entries (one-way lanes: per side)
  int samples_off_entry = 0;          // first sample farther than tolerance from its entry
  int samples_off_exit = 0;           // last sample + one step farther than tolerance from its exit
  int samples_outside = 0;            // connections with a sample outside the tile (+ tolerance)
  double max_entry_gap = 0, max_exit_gap = 0;  // [m]
  std::uint16_t complete_masks = 0;   // recomputed
  bool ok() const {
    return entries > 0 && entries_missing_a_side == 0 && exits_without_partner == 0 && partner_mismatches == 0 &&
           components == expected_components && samples_off_entry == 0 && samples_off_exit == 0 && samples_outside == 0;
  }
};

// `tolerance` [m] for sample/portal gaps and for leaving the tile. The exit
// gap is measured from the last sample advanced by the step before it.
TileCheck check_tile(const Patch& tile, double tolerance = 0.1);

struct RandomWalk {
  std::int64_t transitions = 0;  // tile-to-tile transitions made
  std::int64_t dead_ends = 0;    // times no way on was found (must be 0)
  std::int64_t frames = 0;       // samples played
  std::int64_t jumps = 0;        // jumps inside connections played
  int distinct_tiles = 0;        // distinct grid cells visited (up to 1e6 counted)
  int max_distance = 0;          // largest Chebyshev distance from the start cell [tiles]
};

// A character walks `transitions` times from tile to tile over an unbounded
// plane where every cell is `tile` with open-side mask `mask` (15 = omni),
// choosing uniformly among the connections valid in that mask at each entry;
// an exit leads through its partner into the neighbouring cell. A dead end
// (an entry with no valid connection, or an exit without partner) is
// counted and the walk restarts at a random entry.
RandomWalk random_walk(const Patch& tile, std::int64_t transitions, std::uint64_t seed = 1, int mask = 15);

}  // namespace mp
