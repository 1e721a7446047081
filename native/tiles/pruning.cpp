#include "tiles/pruning.h"

#include <algorithm>

#include "common/error.h"
#include "tiles/strong_components.h"

namespace mp {

void entry_exit_graph(const PruneInput& in, const std::vector<char>& pair_alive,
                      const std::vector<char>& connection_alive, std::vector<std::int64_t>& offsets,
                      std::vector<int>& targets) {
  const int n = in.pairs;
  offsets.assign(static_cast<size_t>(2 * n) + 1, 0);
  const size_t m = in.conn_entry.size();
  for (size_t c = 0; c < m; ++c)
    if (connection_alive[c]) ++offsets[in.conn_entry[c] + 1];
  for (int x = 0; x < n; ++x)
    if (pair_alive[x]) ++offsets[n + x + 1];
  for (int v = 0; v < 2 * n; ++v) offsets[v + 1] += offsets[v];
  targets.assign(static_cast<size_t>(offsets.back()), 0);
  std::vector<std::int64_t> fill(offsets.begin(), offsets.end() - 1);
  for (size_t c = 0; c < m; ++c)
    if (connection_alive[c]) targets[fill[in.conn_entry[c]]++] = n + in.conn_exit[c];
  for (int x = 0; x < n; ++x)
    if (pair_alive[x]) targets[fill[n + x]++] = x;
}

PruneResult prune_for_completeness(const PruneInput& in) {
  const int n = in.pairs;
  const size_t m = in.conn_entry.size();
  require(in.conn_exit.size() == m && static_cast<int>(in.exit_side.size()) == n, "pruning: inconsistent input");
  PruneResult r;
  r.pair_alive.assign(n, 1);
  r.connection_alive.assign(m, 1);
  auto kill_dangling = [&] {
    for (size_t c = 0; c < m; ++c)
      if (r.connection_alive[c] && (!r.pair_alive[in.conn_entry[c]] || !r.pair_alive[in.conn_exit[c]]))
        r.connection_alive[c] = 0;
  };
  std::vector<std::int64_t> offsets;
  std::vector<int> targets;
  for (bool changed = true; changed;) {
    changed = false;
    ++r.rounds;
    if (in.require_omni) {
      std::vector<unsigned char> sides(n, 0);
      for (size_t c = 0; c < m; ++c)
        if (r.connection_alive[c]) sides[in.conn_entry[c]] |= static_cast<unsigned char>(1u << static_cast<int>(in.exit_side[in.conn_exit[c]]));
      for (int e = 0; e < n; ++e) {
        if (r.pair_alive[e] && sides[e] != 0xF) {
          r.pair_alive[e] = 0;
          ++r.removed_by_omni;
          changed = true;
        }
      }
      kill_dangling();
    }
    if (in.keep_largest_scc) {
      entry_exit_graph(in, r.pair_alive, r.connection_alive, offsets, targets);
      int count = 0;
      const std::vector<int> comp = strong_components(offsets, targets, &count);
      std::vector<int> members(count, 0);
      for (int v = 0; v < 2 * n; ++v)
        if (r.pair_alive[v % n]) ++members[comp[v]];
      const int best = count ? static_cast<int>(std::max_element(members.begin(), members.end()) - members.begin()) : -1;
      for (int e = 0; e < n; ++e) {
        if (r.pair_alive[e] && (comp[e] != best || comp[n + e] != best)) {
          r.pair_alive[e] = 0;
          ++r.removed_by_scc;
          changed = true;
        }
      }
      kill_dangling();
    }
  }
  return r;
}

}  // namespace mp
