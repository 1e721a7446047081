// Unit tests of the tile builder's small parts: tile geometry, Tarjan,
// crossings of a synthetic path, symmetric copies, pruning rules.
#include <algorithm>
#include <cmath>
#include <random>

#include "check.h"
#include "tiles/portals.h"
#include "tiles/pruning.h"
#include "tiles/strong_components.h"
#include "tiles/tile_geometry.h"

using namespace mp;

TEST(perimeter_coordinate_runs_counter_clockwise) {
  CHECK_NEAR(perimeter_coordinate(0.4, 0.0, 1.6), 0.4, 1e-12);
  CHECK_NEAR(perimeter_coordinate(1.6, 0.4, 1.6), 2.0, 1e-12);
  CHECK_NEAR(perimeter_coordinate(0.4, 1.6, 1.6), 2 * 1.6 + 1.2, 1e-12);
  CHECK_NEAR(perimeter_coordinate(0.0, 0.4, 1.6), 3 * 1.6 + 1.2, 1e-12);
  CHECK_NEAR(outside_distance(1.9, 0.5, 1.6), 0.3, 1e-12);
  CHECK_NEAR(boundary_distance(0.5, 0.7, 1.6), 0.5, 1e-12);
}

TEST(tarjan_finds_two_cycles_and_a_tail) {
  // 0 -> 1 -> 2 -> 0, 2 -> 3, 3 -> 4 -> 3, 5 alone.
  std::vector<std::int64_t> offsets = {0, 1, 2, 4, 5, 6, 6};
  std::vector<int> targets = {1, 2, 0, 3, 4, 3};
  int count = 0;
  auto c = strong_components(offsets, targets, &count);
  CHECK(count == 3);
  CHECK(c[0] == c[1] && c[1] == c[2]);
  CHECK(c[3] == c[4] && c[3] != c[0]);
  CHECK(c[5] != c[0] && c[5] != c[3]);
}

namespace {

// reach[u][v]: v can be reached from u (u itself included), by repeated
// relaxation over the edge list: the brute-force oracle for Tarjan.
std::vector<std::vector<char>> reachability(int n, const std::vector<std::int64_t>& offsets,
                                            const std::vector<int>& targets) {
  std::vector<std::vector<char>> reach(n, std::vector<char>(n, 0));
  for (int u = 0; u < n; ++u) reach[u][u] = 1;
  for (bool grew = true; grew;) {
    grew = false;
    for (int u = 0; u < n; ++u)
      for (int v = 0; v < n; ++v)
        if (reach[u][v])
          for (std::int64_t e = offsets[v]; e < offsets[v + 1]; ++e)
            if (!reach[u][targets[e]]) {
              reach[u][targets[e]] = 1;
              grew = true;
            }
  }
  return reach;
}

}  // namespace

TEST(tarjan_matches_mutual_reachability_on_random_graphs) {
  // Sparse to dense graphs with self loops and repeated edges: same
  // component exactly when each node reaches the other, ids numbered
  // 0..count-1, and every edge goes to a component completed no later
  // (reverse topological order of the condensation).
  std::mt19937 rng(16);
  for (int trial = 0; trial < 300; ++trial) {
    const int n = 1 + trial % 40;
    const double density = (trial % 7 + 1) / (3.0 * n);
    std::bernoulli_distribution edge(std::min(1.0, density));
    std::vector<std::int64_t> offsets{0};
    std::vector<int> targets;
    for (int u = 0; u < n; ++u) {
      for (int v = 0; v < n; ++v)
        for (int copies = edge(rng) + (trial % 5 == 0 && edge(rng)); copies > 0; --copies) targets.push_back(v);
      offsets.push_back(static_cast<std::int64_t>(targets.size()));
    }
    int count = 0;
    const std::vector<int> c = strong_components(offsets, targets, &count);
    const auto reach = reachability(n, offsets, targets);
    std::vector<char> used(count, 0);
    for (int u = 0; u < n; ++u) {
      CHECK(c[u] >= 0 && c[u] < count);
      used[c[u]] = 1;
      for (int v = 0; v < n; ++v) CHECK((c[u] == c[v]) == (reach[u][v] && reach[v][u]));
      for (std::int64_t e = offsets[u]; e < offsets[u + 1]; ++e) CHECK(c[u] >= c[targets[e]]);
    }
    CHECK(std::find(used.begin(), used.end(), 0) == used.end());
  }
  const std::vector<std::int64_t> one_node{0, 1};
  const std::vector<int> edge_out{1};
  CHECK_THROWS(strong_components(one_node, edge_out), "out of range");
}

TEST(crossings_of_a_straight_path) {
  Database db;
  Joint j;
  j.name = "Hips";
  db.skeleton.joints.push_back(j);
  db.fps = 30;
  db.takes.push_back({"synthetic", 0, 100});
  GroundPath g;
  for (int f = 0; f < 100; ++f) {  // 0.05 m per frame along +X at y = 0.5: 5 m
    g.x.push_back(0.05 * f + 0.01);
    g.y.push_back(0.5);
    g.yaw.push_back(0.0);
    g.height.push_back(0.9);
  }
  TileParams p;
  p.grid_offsets = 1;
  PortalSet s = find_crossings(db, g, p);
  CHECK(s.base_count == 3);  // lines x = 1.6, 3.2, 4.8
  for (int i = 0; i < s.base_count; ++i) {
    CHECK(s.exits[i].side == Side::East && s.entries[i].side == Side::West);
    CHECK_NEAR(s.exits[i].x, 1.6, 1e-12);
    CHECK_NEAR(s.entries[i].x, 0.0, 1e-12);
    CHECK_NEAR(s.entries[i].y, 0.5, 1e-9);
  }
  CHECK_NEAR(s.entries[0].time, (1.6 - 0.01) / 0.05, 1e-9);
  add_symmetric_copies(s, p.size);
  CHECK(s.entries.size() == 12);
  // A quarter turn takes the west entry (0, 0.5) heading 0 to the south side (1.1, 0) heading pi/2.
  const PortalSeed& r = s.entries[3];
  CHECK(r.side == Side::South);
  CHECK_NEAR(r.x, 1.1, 1e-9);
  CHECK_NEAR(r.y, 0.0, 1e-9);
  CHECK_NEAR(r.heading, M_PI / 2, 1e-9);
}

TEST(omni_rule_removes_entries_missing_a_side) {
  // Two pairs; entry 0 reaches all four exits' sides, entry 1 only one.
  PruneInput in;
  in.pairs = 4;
  in.exit_side = {Side::South, Side::East, Side::North, Side::West};
  in.conn_entry = {0, 0, 0, 0, 1};
  in.conn_exit = {0, 1, 2, 3, 0};
  in.keep_largest_scc = false;
  PruneResult r = prune_for_completeness(in);
  // Round 1 removes pairs 1..3 (their entries have no connection); entry 0
  // thereby loses three sides and goes in round 2.
  CHECK(!r.pair_alive[0] && !r.pair_alive[1] && !r.pair_alive[2] && !r.pair_alive[3]);
  CHECK(r.removed_by_omni == 4);
  CHECK(r.rounds == 3);
  for (char c : r.connection_alive) CHECK(!c);
}

TEST(turn_rule_keeps_entries_without_u_turns_and_drops_u_turn_connections) {
  // Four pairs, one per side; every entry goes straight on and turns both
  // ways (the three exits off its own side); entry 0 also has a U-turn.
  PruneInput in;
  in.pairs = 4;
  in.exit_side = {Side::South, Side::East, Side::North, Side::West};  // entry i lies opposite exit i
  for (int e = 0; e < 4; ++e)
    for (int x = 0; x < 4; ++x)
      if (x != (e + 2) % 4) {
        in.conn_entry.push_back(e);
        in.conn_exit.push_back(x);
      }
  in.conn_entry.push_back(0);  // entry 0 is on the north side; exit 2 leaves north: a U-turn
  in.conn_exit.push_back(2);
  const PruneResult omni = prune_for_completeness(in);
  int alive = 0;
  for (char a : omni.pair_alive) alive += a;
  CHECK(alive == 0);  // the omni rule needs a U-turn from every entry
  use_turn_rule(in);
  const PruneResult turns = prune_for_completeness(in);
  for (char a : turns.pair_alive) CHECK(a);
  for (size_t c = 0; c + 1 < in.conn_entry.size(); ++c) CHECK(turns.connection_alive[c]);
  CHECK(!turns.connection_alive.back());  // the U-turn is dropped
}
