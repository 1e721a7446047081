#include "tiles/pruning.h"

#include <algorithm>

#include "common/error.h"
#include "tiles/strong_components.h"

namespace mp {

namespace {

// entry_exit_graph over the alive connections listed in `live` (ascending,
// so the targets come in the order entry_exit_graph gives them).
void live_graph(const PruneInput& in, const std::vector<char>& pair_alive, const std::vector<size_t>& live,
                std::vector<std::int64_t>& offsets, std::vector<int>& targets) {
  const int n = in.pairs;
  offsets.assign(static_cast<size_t>(2 * n) + 1, 0);
  for (const size_t c : live) ++offsets[in.conn_entry[c] + 1];
  for (int x = 0; x < n; ++x)
    if (pair_alive[x]) ++offsets[n + x + 1];
  for (int v = 0; v < 2 * n; ++v) offsets[v + 1] += offsets[v];
  targets.assign(static_cast<size_t>(offsets.back()), 0);
  std::vector<std::int64_t> fill(offsets.begin(), offsets.end() - 1);
  for (const size_t c : live) targets[fill[in.conn_entry[c]]++] = n + in.conn_exit[c];
  for (int x = 0; x < n; ++x)
    if (pair_alive[x]) targets[fill[n + x]++] = x;
}

}  // namespace

void entry_exit_graph(const PruneInput& in, const std::vector<char>& pair_alive,
                      const std::vector<char>& connection_alive, std::vector<std::int64_t>& offsets,
                      std::vector<int>& targets) {
  std::vector<size_t> live;
  for (size_t c = 0; c < in.conn_entry.size(); ++c)
    if (connection_alive[c]) live.push_back(c);
  live_graph(in, pair_alive, live, offsets, targets);
}

void use_lane_rule(PruneInput& in, bool need_back) {
  for (int s = 0; s < 4; ++s) {
    const int straight = 1 << ((s + 2) % 4), back = 1 << s;
    in.need[static_cast<size_t>(s)] = static_cast<std::uint8_t>(straight | (need_back ? back : 0));
    in.allowed[static_cast<size_t>(s)] = static_cast<std::uint8_t>(straight | back);
    // With U-turns a lane's two directions join: one group per axis. Without
    // them each direction is its own network: one group per entry side.
    in.scc_group[static_cast<size_t>(s)] = static_cast<std::uint8_t>(need_back ? s % 2 : s);
  }
}

void use_turn_rule(PruneInput& in) {
  for (int s = 0; s < 4; ++s) {
    in.need[static_cast<size_t>(s)] = static_cast<std::uint8_t>(0xF & ~(1 << s));
    in.allowed[static_cast<size_t>(s)] = in.need[static_cast<size_t>(s)];
    in.scc_group[static_cast<size_t>(s)] = 0;
  }
}

namespace {

// Entry i is the partner of exit i, so it lies on the opposite side.
int entry_side(const PruneInput& in, int pair) { return (static_cast<int>(in.exit_side[static_cast<size_t>(pair)]) + 2) % 4; }

// Rule (b): per group the component with most alive nodes of that group's pairs.
std::vector<int> best_component_per_group(const PruneInput& in, const std::vector<char>& pair_alive,
                                          const std::vector<int>& comp, int count) {
  const int n = in.pairs;
  std::vector<std::vector<int>> members(4, std::vector<int>(static_cast<size_t>(count), 0));
  for (int v = 0; v < 2 * n; ++v)
    if (pair_alive[v % n]) ++members[in.scc_group[static_cast<size_t>(entry_side(in, v % n))]][comp[v]];
  std::vector<int> best(4, -1);
  for (size_t g = 0; g < 4; ++g) {
    if (!count) continue;
    const auto it = std::max_element(members[g].begin(), members[g].end());
    if (*it > 0) best[g] = static_cast<int>(it - members[g].begin());
  }
  return best;
}

}  // namespace

PruneResult prune_for_completeness(const PruneInput& in) {
  const int n = in.pairs;
  const size_t m = in.conn_entry.size();
  require(in.conn_exit.size() == m && static_cast<int>(in.exit_side.size()) == n, "pruning: inconsistent input");
  PruneResult r;
  r.pair_alive.assign(n, 1);
  r.connection_alive.assign(m, 1);
  for (size_t c = 0; c < m; ++c) {
    const int allowed = in.allowed[static_cast<size_t>(entry_side(in, in.conn_entry[c]))];
    if (!((allowed >> static_cast<int>(in.exit_side[static_cast<size_t>(in.conn_exit[c])])) & 1)) r.connection_alive[c] = 0;
  }
  // The alive connections, ascending: each round reads only these (most
  // connections die in the first rounds).
  std::vector<size_t> live;
  for (size_t c = 0; c < m; ++c)
    if (r.connection_alive[c]) live.push_back(c);
  auto kill_dangling = [&] {
    size_t kept = 0;
    for (const size_t c : live) {
      if (r.pair_alive[in.conn_entry[c]] && r.pair_alive[in.conn_exit[c]]) live[kept++] = c;
      else r.connection_alive[c] = 0;
    }
    live.resize(kept);
  };
  std::vector<std::int64_t> offsets;
  std::vector<int> targets;
  for (bool changed = true; changed;) {
    changed = false;
    ++r.rounds;
    if (in.require_omni) {
      std::vector<unsigned char> sides(n, 0);
      for (const size_t c : live)
        sides[in.conn_entry[c]] |= static_cast<unsigned char>(1u << static_cast<int>(in.exit_side[in.conn_exit[c]]));
      for (int e = 0; e < n; ++e) {
        const unsigned char need = in.need[static_cast<size_t>(entry_side(in, e))];
        if (r.pair_alive[e] && (sides[e] & need) != need) {
          r.pair_alive[e] = 0;
          ++r.removed_by_omni;
          changed = true;
        }
      }
      kill_dangling();
    }
    if (in.keep_largest_scc) {
      live_graph(in, r.pair_alive, live, offsets, targets);
      int count = 0;
      const std::vector<int> comp = strong_components(offsets, targets, &count);
      const std::vector<int> best = best_component_per_group(in, r.pair_alive, comp, count);
      for (int e = 0; e < n; ++e) {
        const int b = best[in.scc_group[static_cast<size_t>(entry_side(in, e))]];
        if (r.pair_alive[e] && (comp[e] != b || comp[n + e] != b)) {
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
