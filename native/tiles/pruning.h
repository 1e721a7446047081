#pragma once
// Pruning for completeness (docs/technique.md, tiles step 4). Entries and exits come in
// partner pairs (exit i leads into the neighbour's entry i). Alternate until
// nothing changes:
//   (a) omni: an entry without a connection to each of the four sides is
//       removed, with its partner exit;
//   (b) no dead ends: in the graph of entries and exits (connection edges
//       entry -> exit, partner edges exit i -> entry i) only the largest
//       strongly connected component is kept.
// A connection dies with either end.
#include <cstdint>
#include <vector>

#include "library/patch.h"

namespace mp {

struct PruneInput {
  int pairs = 0;                   // entries = exits = pairs; exit i's partner is entry i
  std::vector<Side> exit_side;     // per exit
  std::vector<int> conn_entry, conn_exit;  // per connection
  bool require_omni = true;
  bool keep_largest_scc = true;
};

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
