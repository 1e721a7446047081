#pragma once
// Pruning for completeness (docs/technique.md, tiles step 4). Entries and exits come in
// partner pairs (exit i leads into the neighbour's entry i). Alternate until
// nothing changes:
//   (a) ways out: an entry without a connection to each side it needs
//       (omni: all four; a lane: straight on and back) is removed, with
//       its partner exit;
//   (b) no dead ends: in the graph of entries and exits (connection edges
//       entry -> exit, partner edges exit i -> entry i) only the largest
//       strongly connected component is kept (per group of entry sides:
//       lanes keep the largest east-west and the largest north-south one,
//       which never share a node).
// A connection dies with either end.
#include <array>
#include <cstdint>
#include <vector>

#include "library/patch.h"

namespace mp {

struct PruneInput {
  int pairs = 0;                   // entries = exits = pairs; exit i's partner is entry i
  std::vector<Side> exit_side;     // per exit
  std::vector<int> conn_entry, conn_exit;  // per connection
  bool require_omni = true;        // apply rule (a) with `need`
  bool keep_largest_scc = true;
  // Rule (a): an entry on side s needs a connection to every side in need[s]
  // (bit k = side k). The default is the omni rule.
  std::array<std::uint8_t, 4> need{{0xF, 0xF, 0xF, 0xF}};
  // Rule (b): the largest component is kept per group of entry sides.
  std::array<std::uint8_t, 4> scc_group{{0, 0, 0, 0}};
  // Connections from an entry on side s may end only on the sides in
  // allowed[s]; others are dropped first (lanes: no turns).
  std::array<std::uint8_t, 4> allowed{{0xF, 0xF, 0xF, 0xF}};
};

// The lane rule: connections go straight on or back (turns are dropped),
// entries need straight on and back (U-turn); east-west and
// north-south entries form separate groups. Straight cells and dead ends of
// lanes along both axes are then complete (docs/tiles.md, "Lane tiles").
// need_back false: straight on only, one group per direction of travel
// (one-way networks: no U-turn joins the two directions of a lane).
void use_lane_rule(PruneInput& in, bool need_back = true);

// The turn rule, for data that turns but never reverses within a tile (e.g.
// Bandai's feminine and masculine walks): entries need straight on, left and
// right; U-turn connections are dropped, so a tile of this family has none
// (tile_check.cpp tells it by that). Every kind but dead ends is complete.
void use_turn_rule(PruneInput& in);

struct PruneResult {
  std::vector<char> pair_alive;        // per entry/exit pair
  std::vector<char> connection_alive;  // per connection
  int removed_by_omni = 0;   // pairs removed by rule (a)
  int removed_by_scc = 0;    // pairs removed by rule (b)
  int rounds = 0;
};

PruneResult prune_for_completeness(const PruneInput& in);

// The entry/exit graph in CSR form (nodes: entries 0..pairs-1, exits
// pairs..2*pairs-1) over the alive pairs and connections.
void entry_exit_graph(const PruneInput& in, const std::vector<char>& pair_alive,
                      const std::vector<char>& connection_alive, std::vector<std::int64_t>& offsets,
                      std::vector<int>& targets);

}  // namespace mp
