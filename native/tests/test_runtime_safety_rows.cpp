// The safety tables kept once per distinct cell row (runtime/safety.h)
// against a brute per-state computation (the definitions state by state:
// peel the walkable live states without a successor left, props backwards
// from the safe floor, distances relaxed until nothing changes), on
// layouts with borders, holes, forbidden cells, many entries and a prop;
// and the byte limit that replaced the planning-state limit.
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "check.h"
#include "common/error.h"
#include "common/limits.h"
#include "runtime/crowd.h"
#include "runtime/world.h"
#include "runtime_props_synthetic.h"
#include "runtime_synthetic.h"

using namespace mp;

namespace {

struct Brute {
  std::vector<std::uint8_t> safe;
  std::vector<std::int32_t> dist;
  int floor = 0, all = 0;
};

void brute_floor(const World& w, Brute& b) {
  std::vector<std::int32_t> count(static_cast<size_t>(w.tile_state_count()), 0), work;
  for (int c = 0; c < w.cell_count(); ++c) {
    if (w.effective(c) != CellType::Walkable) continue;
    const std::int32_t* nb = w.tiles().neighbours(c);
    for (int e = 0; e < static_cast<int>(w.patch(c).entries.size()); ++e) {
      if (!w.live(c, e)) continue;
      int n = 0;
      for (int sd = 0; sd < 4; ++sd)
        if (nb[sd] >= 0 && ((w.mask(c) >> sd) & 1) && w.effective(nb[sd]) == CellType::Walkable)
          n += w.table(c).side_count[static_cast<size_t>(e) * 4 + static_cast<size_t>(sd)];
      const int s = w.state(c, e);
      count[static_cast<size_t>(s)] = n;
      b.safe[static_cast<size_t>(s)] = 1;
      if (n == 0) work.push_back(s);
    }
  }
  for (int s : work) b.safe[static_cast<size_t>(s)] = 0;
  while (!work.empty()) {
    const int s = work.back();
    work.pop_back();
    const int c2 = w.state_cell(s);
    w.for_each_predecessor(c2, s - w.state(c2, 0), [&](int c, int e) {
      const int sp = w.state(c, e);
      if (b.safe[static_cast<size_t>(sp)] && --count[static_cast<size_t>(sp)] == 0) {
        b.safe[static_cast<size_t>(sp)] = 0;
        work.push_back(sp);
      }
    });
  }
  for (int s = 0; s < w.tile_state_count(); ++s) b.floor += b.safe[static_cast<size_t>(s)];
}

Brute brute_safety(const World& w) {
  const int T = w.tile_state_count(), S = w.state_count();
  Brute b;
  b.safe.assign(static_cast<size_t>(S), 0);
  brute_floor(w, b);
  std::vector<std::int32_t> work;  // props: backwards from the safe floor through prop edges
  for (int s = 0; s < T; ++s)
    if (b.safe[static_cast<size_t>(s)]) work.push_back(s);
  while (!work.empty()) {
    const int s = work.back();
    work.pop_back();
    const auto [q0, q1] = w.props().in_range(s);
    for (std::int32_t q = q0; q < q1; ++q) {
      const int src = w.props().in()[static_cast<size_t>(q)];
      if (src < T || b.safe[static_cast<size_t>(src)]) continue;
      b.safe[static_cast<size_t>(src)] = 1;
      work.push_back(src);
    }
  }
  for (auto v : b.safe) b.all += v;
  b.dist.assign(static_cast<size_t>(S), World::kFar);
  std::vector<std::int32_t> unsafe;
  for (int s = 0; s < S; ++s) {
    if (b.safe[static_cast<size_t>(s)]) b.dist[static_cast<size_t>(s)] = 0;
    else if (s >= T || w.live(w.state_cell(s), s - w.state(w.state_cell(s), 0))) unsafe.push_back(s);
  }
  for (bool changed = true; changed;) {
    changed = false;
    for (int s : unsafe)
      w.for_each_move(s, [&](const Move& m, int to) {
        if (to < 0 || m.kind == SegKind::BridgeIn || b.dist[static_cast<size_t>(to)] == World::kFar) return;
        if (b.dist[static_cast<size_t>(to)] + 1 < b.dist[static_cast<size_t>(s)]) {
          b.dist[static_cast<size_t>(s)] = b.dist[static_cast<size_t>(to)] + 1;
          changed = true;
        }
      });
  }
  return b;
}

// Every state's safety and distance, and the counts, equal the brute ones.
void check_like_brute(const World& w) {
  const Brute b = brute_safety(w);
  int wrong_safe = 0, wrong_dist = 0;
  for (int s = 0; s < w.state_count(); ++s) {
    wrong_safe += w.safe(s) != (b.safe[static_cast<size_t>(s)] != 0);
    wrong_dist += w.dist_safe(s) != b.dist[static_cast<size_t>(s)];
  }
  CHECK(wrong_safe == 0);
  CHECK(wrong_dist == 0);
  CHECK(w.safe_floor_state_count() == b.floor);
  CHECK(w.safe_state_count() == b.all);
}

}  // namespace

TEST(rows_match_brute_on_uniform_and_holed_grids) {
  const Library lib = mp_test::synthetic_library();
  World plain(lib, mp_test::walkable_grid(13, 9));
  check_like_brute(plain);
  // Interior cells share rows: far fewer distinct rows than cells.
  CHECK(plain.safety().safe_row_count() < 13 * 9 / 2);
  Layout l = mp_test::walkable_grid(17, 15);
  std::uint32_t h = 7;
  for (int c = 0; c < l.width * l.height; ++c) {
    h = h * 1664525u + 1013904223u;
    if ((h >> 24) % 9 == 0) l.cells[static_cast<size_t>(c)].type = CellType::Forbidden;
  }
  for (int j = 4; j < 7; ++j)
    for (int i = 5; i < 9; ++i) l.cells[static_cast<size_t>(l.index(i, j))].type = CellType::Empty;  // a hole
  l.cells[static_cast<size_t>(l.index(12, 0))].type = CellType::Empty;  // a notch in the border
  World holed(lib, l);
  check_like_brute(holed);
}

TEST(rows_match_brute_with_many_entries_and_a_prop) {
  const Library many = mp_test::many_entry_library(5, true);
  Layout fl = mp_test::walkable_grid(11, 7);
  for (int j = 1; j < 6; ++j) fl.cells[static_cast<size_t>(fl.index(4, j))].type = CellType::Forbidden;
  fl.cells[static_cast<size_t>(fl.index(8, 3))].type = CellType::Empty;
  World w(many, fl);
  check_like_brute(w);
  int seat, row;
  Library lib = mp_test::props_library(&seat, &row);
  Layout L = mp_test::walkable_grid(6, 5);
  PropInstance p;
  p.name = "chair";
  p.patch = seat;
  p.x = 2.4;
  p.y = 2.4;
  p.capacity = 1;
  p.use_probability = 1.0;
  L.props.push_back(p);
  const PropLinks links = mp_test::seat_links(lib, L, L.props[0]);
  World with_prop(lib, L, std::vector<PropLinks>{links});
  CHECK(with_prop.state_count() > with_prop.tile_state_count());
  check_like_brute(with_prop);
}

TEST(uniform_grid_stores_few_rows) {
  // A uniform grid's rows repeat: the count of distinct rows does not grow
  // with the grid (borders and corners only), and the tables cost a few
  // bytes per cell, not per state.
  const Library lib = mp_test::many_entry_library(40, true);  // 52 entries
  World small(lib, mp_test::walkable_grid(20, 20)), large(lib, mp_test::walkable_grid(90, 90));
  check_like_brute(small);
  CHECK(large.safety().safe_row_count() == small.safety().safe_row_count());
  CHECK(large.safety().dist_row_count() == small.safety().dist_row_count());
  CHECK(small.tile_state_count() == 20 * 20 * 52);
  const std::int64_t per_cell = large.table_bytes() / large.cell_count();
  CHECK(per_cell < 40);  // per state it would be 52 x 5 bytes
}

TEST(layout_over_the_old_state_limit_plans) {
  // 120 x 120 cells x 4,012 entries = 57.8 M states: refused by the old
  // 50,000,000-state limit, planned now (its tables are a few MB).
  const Library lib = mp_test::many_entry_library(4000, true);
  World w(lib, mp_test::walkable_grid(120, 120));
  CHECK(w.tile_state_count() == 120 * 120 * 4012);
  CHECK(w.table_bytes() < 20'000'000);
  CrowdParams params;
  params.characters = 200;
  params.seed = 3;
  Crowd crowd(lib, w.layout(), params);
  const int F = 120;
  std::vector<float> roots(static_cast<size_t>(200 * F * 3));
  crowd.step(F, nullptr, roots.data());
  CHECK(crowd.stats().decisions >= 200);
  CHECK(crowd.stats().dead_ends == 0);
  // Every character is on the grid and walked (the roots moved).
  double moved = 0;
  for (int k = 0; k < 200; ++k) {
    const float* a = &roots[static_cast<size_t>(k * F) * 3];
    const float* b = &roots[static_cast<size_t>(k * F + F - 1) * 3];
    moved += std::hypot(b[0] - a[0], b[1] - a[1]);
    CHECK(crowd.world().cell_at(b[0], b[1]) >= 0);
  }
  CHECK(moved / 200 > 1.0);
}

TEST(goal_field_counts_against_the_byte_limit) {
  // 250 x 250 x 4,012 = 250.75 M states: the tables fit, a goal's flow
  // field (4 bytes per state) would pass kMaxWorldTableBytes: refused,
  // nothing changes.
  const Library lib = mp_test::many_entry_library(4000, true);
  World w(lib, mp_test::walkable_grid(250, 250));
  CHECK(static_cast<std::int64_t>(w.state_count()) * 4 > limits::kMaxWorldTableBytes);
  CHECK_THROWS(w.set_goal(w.layout().index(10, 10)), "the goal's flow field");
  CHECK(w.goal() == -1);
  CHECK(w.dist_goal(0) == World::kFar);
  World small(lib, mp_test::walkable_grid(12, 12));
  small.set_goal(small.layout().index(5, 5));
  CHECK(small.dist_goal(small.state(small.layout().index(5, 5), 0)) == 0);
}
