// Props in the runtime on the synthetic library with hand-made PropLinks:
// the prop graph (states, blocked connections, safety), the random walk,
// the crowd playing bridges and patch connections (occupancy, rows crossed,
// root continuity), move_prop, and errors that change nothing.
#include <cstring>

#include "check.h"
#include "common/error.h"
#include "runtime/crowd.h"
#include "runtime/prop_reach.h"
#include "runtime/random_walk.h"
#include "runtime/world.h"
#include "runtime_props_synthetic.h"

using namespace mp;
using mp_test::find_conn;

namespace {

Layout plain_grid(int w, int h) {
  Layout l;
  l.width = w;
  l.height = h;
  l.cells.resize(static_cast<size_t>(w * h));
  for (Cell& c : l.cells) {
    c.type = CellType::Walkable;
    c.patch = 0;
  }
  return l;
}

PropInstance seat_at(int seat, double x, double y, const char* name = "chair") {
  PropInstance p;
  p.name = name;
  p.patch = seat;
  p.x = x;
  p.y = y;
  p.capacity = 1;
  p.use_probability = 1.0;
  return p;
}

// A row of `periods` middles along +X on the line y = inst.y, lower end's
// west face at inst.x - 0.5 (centre of part 0 = (inst.x, inst.y)), joined to
// the floor at both ends: in and out of the lower end from the west, of the
// upper end from the east, on the tile portals at the row's height.
PropLinks row_links(const Library& lib, const Layout& L, const PropInstance& inst) {
  PropLinks links;
  const int parts = inst.periods + 2;
  for (int p = 0; p < parts; ++p) {
    PlacedPart pp;
    pp.patch = p == 0 ? inst.patch : p == parts - 1 ? inst.patch + 2 : inst.patch + 1;
    pp.x = inst.x - 0.5 + p;
    pp.y = inst.y - 0.5;
    links.parts.push_back(pp);
  }
  const double s = lib.patches[0].size_x;
  const Patch& tile = lib.patches[0];
  // West end: the cell holding the lower end's west face; tile portals on its
  // west side at the row's height (offset 0.8 = index 1 of the side).
  const int jw = static_cast<int>(std::floor((inst.y - L.origin_y) / s));
  const int iw = static_cast<int>(std::floor((inst.x - 0.5 - L.origin_x) / s));
  const int ie = static_cast<int>(std::floor((inst.x - 0.5 + parts - L.origin_x) / s));
  const int west = L.index(iw, jw), east = L.index(ie, jw);
  // into the lower end from the west side's middle entry (index 10), out of it
  // onto the straight connection east entry 4 -> west exit 10
  links.bridges.push_back(mp_test::bridge_in(lib, L, links, west, 10, 0, 0));
  links.bridges.push_back(mp_test::bridge_out(lib, L, links, 0, 1, west, find_conn(tile, 4, 10)));
  // into the upper end from the east side's middle entry (4), out onto west entry 10 -> east exit 4
  links.bridges.push_back(mp_test::bridge_in(lib, L, links, east, 4, parts - 1, 1));
  links.bridges.push_back(mp_test::bridge_out(lib, L, links, parts - 1, 0, east, find_conn(tile, 10, 4)));
  mp_test::block_under_parts(lib, L, links);
  return links;
}

bool table_has(const World& w, int c, int k) {
  const TileTable& t = w.table(c);
  for (std::int32_t q : t.out_conn)
    if (q == k) return true;
  return false;
}

}  // namespace

TEST(prop_graph_states_blocked_and_safety) {
  int seat, row;
  Library lib = mp_test::props_library(&seat, &row);
  Layout L = plain_grid(4, 4);
  L.props.push_back(seat_at(seat, 2.4, 2.4));
  const PropLinks links = mp_test::seat_links(lib, L, L.props[0]);
  CHECK(!links.blocked_cell.empty());
  World w(lib, L, std::vector<PropLinks>{links});
  CHECK(w.state_count() == w.tile_state_count() + 2);
  // every blocked connection is gone from its cell's table, the others stay
  for (size_t b = 0; b < links.blocked_cell.size(); ++b) CHECK(!table_has(w, links.blocked_cell[b], links.blocked_conn[b]));
  CHECK(w.blocked_connections() == static_cast<int>(links.blocked_cell.size()));
  World bare(lib, plain_grid(4, 4));
  const int cell = L.index(1, 1);
  CHECK(bare.table(cell).out_conn.size() == w.table(cell).out_conn.size() + links.blocked_cell.size());
  // the seat's entry and exit are safe; a patch connection leads to the exit
  const int entry = w.prop_entry_state(w.active_slot(0), 0, 0), exit = w.prop_exit_state(w.active_slot(0), 0, 0);
  CHECK(w.safe(entry) && w.safe(exit));
  int patch_moves = 0, bridges_in = 0;
  w.for_each_move(entry, [&](const Move& m, int to) {
    CHECK(m.kind == SegKind::Patch && to == exit);
    ++patch_moves;
  });
  CHECK(patch_moves == 2);
  for (int e = 0; e < 3; ++e)
    w.for_each_move(w.state(cell, e), [&](const Move& m, int to) {
      if (m.kind == SegKind::BridgeIn) {
        CHECK(to == entry);
        ++bridges_in;
      }
    });
  CHECK(bridges_in == 3);
  // bridge samples start where the tile entry is and end next to the patch entry
  const SampleSpan sp = w.span(Move{SegKind::BridgeIn, cell, -1, 0, w.active_slot(0), 0});
  double x, y;
  sp.world(sp.samples[0], x, y);
  CHECK_NEAR(x, 1.6 + 0.4, 1e-5);
  CHECK_NEAR(y, 1.6, 1e-5);

  // without bridges out the seat is a trap: unsafe, and no bridge in is offered
  PropLinks trap = links;
  trap.bridges.erase(std::remove_if(trap.bridges.begin(), trap.bridges.end(), [](const Bridge& b) { return !b.into_patch; }),
                     trap.bridges.end());
  World wt(lib, L, std::vector<PropLinks>{trap});
  CHECK(!wt.safe(wt.prop_entry_state(0, 0, 0)));
  const RandomWalkStats rt = random_walk(wt, 100000, 3);
  CHECK(rt.dead_ends == 0);
  CHECK(rt.bridges_in[0] == 0);
  // blocking every way out of a tile entry makes that state unsafe, and the walk never enters it
  PropLinks cut = links;
  const Patch& tile = lib.patches[0];
  const int victim = L.index(2, 2);
  for (size_t k = 0; k < tile.connections.size(); ++k)
    if (tile.connections[k].entry == 1) {
      cut.blocked_cell.push_back(victim);
      cut.blocked_conn.push_back(static_cast<int>(k));
    }
  World wc(lib, L, std::vector<PropLinks>{cut});
  CHECK(!wc.safe(wc.state(victim, 1)));
  CHECK(wc.safe(wc.state(victim, 0)));
  const RandomWalkStats rc = random_walk(wc, 100000, 4);
  CHECK(rc.dead_ends == 0);
  CHECK(rc.unsafe_floor_states >= 1);
}

TEST(bad_props_and_links_are_refused) {
  int seat, row;
  Library lib = mp_test::props_library(&seat, &row);
  Layout L = plain_grid(4, 4);
  L.props.push_back(seat_at(seat, 2.4, 2.4));
  PropLinks links = mp_test::seat_links(lib, L, L.props[0]);
  Layout bad = L;
  bad.props[0].patch = 0;
  CHECK_THROWS(World(lib, bad, std::vector<PropLinks>{links}), "not a prop patch");
  bad = L;
  bad.props[0].patch = row + 1;  // a middle is not a row's lower end
  CHECK_THROWS(World(lib, bad, std::vector<PropLinks>{links}), "not a prop patch");
  bad = L;
  bad.props[0].use_probability = 1.5;
  CHECK_THROWS(World(lib, bad, std::vector<PropLinks>{links}), "use_probability");
  bad = L;
  bad.props[0].x = std::nan("");
  CHECK_THROWS(World(lib, bad, std::vector<PropLinks>{links}), "finite");
  bad = L;
  bad.props.push_back(L.props[0]);
  CHECK_THROWS(World(lib, bad, std::vector<PropLinks>{links, links}), "two props are named 'chair'");
  PropLinks wrong = links;
  wrong.bridges[0].portal = 5;
  CHECK_THROWS(World(lib, L, std::vector<PropLinks>{wrong}), "prop 'chair': bridge 0");
  wrong = links;
  wrong.parts.push_back(wrong.parts[0]);
  CHECK_THROWS(World(lib, L, std::vector<PropLinks>{wrong}), "2 parts");
  wrong = links;
  wrong.blocked_conn[0] = 99999;
  CHECK_THROWS(World(lib, L, std::vector<PropLinks>{wrong}), "blocked connection");
  CHECK_THROWS(World(lib, L, std::vector<PropLinks>{}), "0 prop links for 1");
}

TEST(random_walk_uses_seat_and_crosses_row_both_ways) {
  int seat, row;
  Library lib = mp_test::props_library(&seat, &row);
  Layout L = plain_grid(6, 4);
  L.props.push_back(seat_at(seat, 2.4, 4.0));
  PropInstance r;
  r.name = "hurdles";
  r.patch = row;
  r.periods = 2;
  r.x = 2.5;  // parts over x in [2.0, 6.0], crossing on y = 2.4
  r.y = 2.4;
  r.capacity = 0;
  r.use_probability = 0.8;
  L.props.push_back(r);
  std::vector<PropLinks> links{mp_test::seat_links(lib, L, L.props[0]), row_links(lib, L, L.props[1])};
  World w(lib, L, links);
  const RandomWalkStats st = random_walk(w, 1000000, 11);
  std::fprintf(stderr, "random walk: %lld transitions in %.3f s, %lld dead ends, seat %lld uses, row %lld/%lld crossings\n",
               (long long)st.transitions, st.seconds, (long long)st.dead_ends, (long long)st.bridges_in[0],
               (long long)st.crossings_forward[1], (long long)st.crossings_backward[1]);
  CHECK(st.transitions == 1000000);
  CHECK(st.dead_ends == 0);
  for (size_t p = 0; p < lib.patches.size(); ++p) CHECK(st.per_patch[p] > 0);
  CHECK(st.bridges_in[0] > 0 && st.bridges_out[0] == st.bridges_in[0]);
  CHECK(st.crossings_forward[1] > 0 && st.crossings_backward[1] > 0);
  CHECK(st.bridges_in[1] >= st.crossings_forward[1] + st.crossings_backward[1]);
  // same seed, same walk
  const RandomWalkStats again = random_walk(w, 1000000, 11);
  CHECK(again.per_patch == st.per_patch && again.distinct_states == st.distinct_states);
}

namespace {

struct PropCrowdRun {
  std::vector<float> roots, rots;
  CrowdStats stats;
};

PropCrowdRun run_prop_crowd(const Library& lib, const Layout& L, int n, int frames, int threads, std::uint64_t seed) {
  CrowdParams p;
  p.characters = n;
  p.seed = seed;
  p.threads = threads;
  PropConnector con = [](const Library& l, const Layout& lay, const PropInstance& inst) {
    return inst.patch == 1 ? mp_test::seat_links(l, lay, inst) : row_links(l, lay, inst);
  };
  Crowd crowd(lib, L, p, con);
  PropCrowdRun r;
  const int J = lib.motion.skeleton.size();
  r.roots.resize(static_cast<size_t>(n) * static_cast<size_t>(frames) * 3);
  r.rots.resize(static_cast<size_t>(n) * static_cast<size_t>(frames) * static_cast<size_t>(J) * 4);
  crowd.step(frames, r.rots.data(), r.roots.data());
  r.stats = crowd.stats();
  return r;
}

}  // namespace

TEST(crowd_uses_props_within_capacity_and_stays_continuous) {
  int seat, row;
  Library lib = mp_test::props_library(&seat, &row);
  CHECK(seat == 1);
  Layout L = plain_grid(6, 4);
  L.props.push_back(seat_at(seat, 2.4, 4.0));
  PropInstance r;
  r.name = "hurdles";
  r.patch = row;
  r.periods = 1;
  r.x = 2.5;
  r.y = 2.4;
  r.capacity = 0;
  r.use_probability = 1.0;
  L.props.push_back(r);
  const int N = 10, F = 30 * 90;
  const PropCrowdRun a = run_prop_crowd(lib, L, N, F, 1, 5);
  const CrowdStats& s = a.stats;
  std::fprintf(stderr, "crowd: seat uses %lld (full %lld, max inside %d), row uses %lld crossings %lld/%lld, segments %lld/%lld/%lld/%lld\n",
               (long long)s.props[0].uses, (long long)s.props[0].full, s.props[0].max_inside, (long long)s.props[1].uses,
               (long long)s.props[1].crossings[0], (long long)s.props[1].crossings[1], (long long)s.segments[0],
               (long long)s.segments[1], (long long)s.segments[2], (long long)s.segments[3]);
  CHECK(s.dead_ends == 0);
  CHECK(s.capacity_exceeded == 0);
  CHECK(s.props[0].uses > 0 && s.props[0].max_inside == 1);
  CHECK(s.props[1].uses > 0 && s.props[1].crossings[0] + s.props[1].crossings[1] > 0);
  CHECK(s.segments[static_cast<int>(SegKind::BridgeIn)] > 0 && s.segments[static_cast<int>(SegKind::Patch)] > 0);
  // root paths stay continuous through bridges and patch connections
  double worst = 0;
  for (int k = 0; k < N; ++k)
    for (int f = 1; f < F; ++f) {
      const float* p0 = &a.roots[static_cast<size_t>((k * F + f - 1) * 3)];
      const float* p1 = p0 + 3;
      worst = std::max(worst, std::hypot(double(p1[0] - p0[0]), double(p1[1] - p0[1])));
    }
  std::fprintf(stderr, "worst root step %.4f m per frame\n", worst);
  CHECK(worst < 0.08);
  // deterministic, whatever the thread count
  const PropCrowdRun b = run_prop_crowd(lib, L, N, F, 2, 5);
  CHECK(std::memcmp(a.roots.data(), b.roots.data(), a.roots.size() * sizeof(float)) == 0);
  CHECK(std::memcmp(a.rots.data(), b.rots.data(), a.rots.size() * sizeof(float)) == 0);
  CHECK(b.stats.props[0].uses == s.props[0].uses);
}

TEST(move_prop_reconnects_and_characters_inside_finish) {
  int seat, row;
  Library lib = mp_test::props_library(&seat, &row);
  Layout L = plain_grid(5, 5);
  L.props.push_back(seat_at(seat, 2.4, 2.4));
  L.props[0].capacity = 2;
  CrowdParams p;
  p.characters = 14;
  p.seed = 2;
  PropConnector con = [](const Library& l, const Layout& lay, const PropInstance& inst) {
    return mp_test::seat_links(l, lay, inst);
  };
  Crowd crowd(lib, L, p, con);
  // wait until somebody is inside the seat, then move it
  int guard = 0;
  while (crowd.prop_inside(0) == 0 && guard++ < 3000) crowd.step(1, nullptr, nullptr);
  CHECK(crowd.prop_inside(0) > 0);
  const int old_slot = crowd.world().active_slot(0);
  crowd.move_prop(0, 5.6, 4.0, 0.0);
  CHECK(crowd.world().active_slot(0) != old_slot);
  CHECK(crowd.world().slot(old_slot).retired);
  CHECK(crowd.world().layout().props[0].x == 5.6);
  // impossible: off the floor -> throws, nothing changes
  const int slots = crowd.world().slot_count();
  CHECK_THROWS(crowd.move_prop(0, 2.4, 0.8, 0.0), "not on the floor");
  CHECK_THROWS(crowd.move_prop(0, std::nan(""), 0.8, 0.0), "finite");
  CHECK(crowd.world().slot_count() == slots && crowd.world().layout().props[0].x == 5.6);
  CHECK(crowd.stats().prop_moves == 1);
  std::vector<float> roots(static_cast<size_t>(14 * 600 * 3));
  crowd.step(600, nullptr, roots.data());
  // the old place has emptied and gone; the new one is used
  CHECK(crowd.world().slot(old_slot).dead);
  CHECK(crowd.stats().dead_ends == 0 && crowd.stats().capacity_exceeded == 0);
  const auto uses_before = crowd.stats().props[0].uses;
  crowd.step(30 * 60, nullptr, nullptr);
  CHECK(crowd.stats().props[0].uses > uses_before);
  CHECK(crowd.stats().props[0].max_inside <= 2);
  double worst = 0;
  for (int k = 0; k < 14; ++k)
    for (int f = 1; f < 600; ++f) {
      const float* p0 = &roots[static_cast<size_t>((k * 600 + f - 1) * 3)];
      worst = std::max(worst, std::hypot(double(p0[3] - p0[0]), double(p0[4] - p0[1])));
    }
  CHECK(worst < 0.08);
}

TEST(full_seat_never_strands_anybody) {
  // Capacity 1, everybody wants to sit: the others walk on.
  int seat, row;
  Library lib = mp_test::props_library(&seat, &row);
  Layout L = plain_grid(3, 3);
  L.props.push_back(seat_at(seat, 2.4, 2.4));
  CrowdParams p;
  p.characters = 8;
  p.seed = 9;
  p.measure = false;
  Crowd crowd(lib, L, p, [](const Library& l, const Layout& lay, const PropInstance& inst) {
    return mp_test::seat_links(l, lay, inst);
  });
  crowd.step(30 * 120, nullptr, nullptr);
  const CrowdStats& s = crowd.stats();
  CHECK(s.dead_ends == 0 && s.capacity_exceeded == 0);
  CHECK(s.props[0].max_inside == 1 && s.props[0].uses > 1);
  CHECK(s.props[0].full > 0);
}

TEST(repaint_and_goal_with_props) {
  int seat, row;
  Library lib = mp_test::props_library(&seat, &row);
  Layout L = plain_grid(6, 4);
  PropInstance r;
  r.name = "hurdles";
  r.patch = row;
  r.periods = 1;
  r.x = 2.5;
  r.y = 2.4;
  r.capacity = 0;
  L.props.push_back(r);
  CrowdParams p;
  p.characters = 6;
  p.seed = 1;
  p.measure = false;
  p.behaviour = Behaviour::Goal;
  p.goal_cell = L.index(5, 1);
  p.spawn_cells = {L.index(0, 1)};
  PropConnector con = [](const Library& l, const Layout& lay, const PropInstance& inst) { return row_links(l, lay, inst); };
  Crowd crowd(lib, L, p, con);
  // the row is a route to the goal like any other
  const World& w = crowd.world();
  const int lower_entry = w.prop_entry_state(w.active_slot(0), 0, 0);
  CHECK(w.safe(lower_entry) && w.dist_goal(lower_entry) != World::kFar);
  crowd.step(30 * 40, nullptr, nullptr);
  CHECK(crowd.stats().goal_reached == 6);
  CHECK(crowd.stats().dead_ends == 0);
  // repaint the cell where the row's west bridges start: they go idle, nobody gets stuck
  crowd.repaint(1, 1, CellType::Forbidden);
  crowd.repaint(0, 1, CellType::Empty);
  crowd.step(30 * 30, nullptr, nullptr);
  CHECK(crowd.stats().dead_ends == 0);
  CHECK(crowd.world().idle_bridges() >= 1);
}

namespace {

// Close pair-frames and approaches (pairs coming within r, once per
// approach) of the output root paths, over all pairs: an oracle that does
// not share the crowd's cell bookkeeping.
struct Closeness {
  long long pair_frames = 0, approaches = 0;
  double min_d = 1e9;
};

Closeness brute_closeness(const std::vector<float>& roots, int n, int frames, double r) {
  Closeness c;
  std::vector<std::uint8_t> was(static_cast<size_t>(n) * static_cast<size_t>(n), 0);
  for (int f = 0; f < frames; ++f)
    for (int a = 0; a < n; ++a)
      for (int b = a + 1; b < n; ++b) {
        const float* pa = &roots[static_cast<size_t>((a * frames + f) * 3)];
        const float* pb = &roots[static_cast<size_t>((b * frames + f) * 3)];
        const double d = std::hypot(double(pa[0] - pb[0]), double(pa[1] - pb[1]));
        c.min_d = std::min(c.min_d, d);
        std::uint8_t& w = was[static_cast<size_t>(a * n + b)];
        if (d < r) {
          ++c.pair_frames;
          if (!w) ++c.approaches;
        }
        w = d < r;
      }
  return c;
}

}  // namespace

TEST(crowd_keeps_its_distance_round_a_busy_seat) {
  // Everybody wants the one seat (use_probability 1, capacity 1, the whole
  // grid within prop_attraction): characters near it must keep the
  // avoidance radius as well as on the same floor without the seat, not
  // converge on it and stand in each other round it.
  int seat, row;
  Library lib = mp_test::props_library(&seat, &row);
  Layout bare = plain_grid(4, 4);
  Layout with = bare;
  with.props.push_back(seat_at(seat, 2.4, 2.4));
  const int N = 10, F = 30 * 60;
  long long bare_frames = 0, with_frames = 0, with_uses = 0;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const PropCrowdRun a = run_prop_crowd(lib, bare, N, F, 1, seed);
    const PropCrowdRun b = run_prop_crowd(lib, with, N, F, 1, seed);
    const Closeness ca = brute_closeness(a.roots, N, F, 0.4), cb = brute_closeness(b.roots, N, F, 0.4);
    std::fprintf(stderr,
                 "seed %llu: no seat %lld close pair-frames (%lld approaches, min %.3f m; stats %lld, %.3f m); "
                 "seat %lld (%lld, min %.3f m; stats %lld, %.3f m), %lld uses, %lld full\n",
                 (unsigned long long)seed, ca.pair_frames, ca.approaches, ca.min_d, (long long)a.stats.close_encounters,
                 a.stats.min_distance, cb.pair_frames, cb.approaches, cb.min_d, (long long)b.stats.close_encounters,
                 b.stats.min_distance, (long long)b.stats.props[0].uses, (long long)b.stats.props[0].full);
    bare_frames += ca.pair_frames;
    with_frames += cb.pair_frames;
    with_uses += b.stats.props[0].uses;
    CHECK(b.stats.capacity_exceeded == 0 && b.stats.dead_ends == 0);
  }
  std::fprintf(stderr, "close pair-frames over 3 seeds: no seat %lld, seat %lld; seat uses %lld\n", bare_frames,
               with_frames, with_uses);
  CHECK(with_uses >= 3);  // the seat is still used
  CHECK(with_frames <= 2 * bare_frames + 60);
}

// The runtime links no offline code (tests/CMakeLists.txt links this test
// against mp_runtime alone), so it cannot fall back on props::connect_prop:
// a layout with props and no connector is refused by name, a layout without
// props needs none, and a given connector is what joins the prop.
TEST(props_need_a_connector_handed_in) {
  int seat, row;
  Library lib = mp_test::props_library(&seat, &row);
  Layout L = plain_grid(4, 4);
  L.props.push_back(seat_at(seat, 2.4, 2.4));
  CHECK_THROWS(World(lib, L), "layout prop 'chair' needs a prop connector");
  CHECK_THROWS(Crowd(lib, L, CrowdParams{}), "layout prop 'chair' needs a prop connector");
  World bare(lib, plain_grid(4, 4));
  CHECK(bare.prop_count() == 0);
  int calls = 0;
  PropConnector con = [&calls](const Library& l, const Layout& lay, const PropInstance& inst) {
    ++calls;
    return mp_test::seat_links(l, lay, inst);
  };
  World joined(lib, L, con);
  CHECK(calls == 1 && joined.state_count() == joined.tile_state_count() + 2);
}

// prop_reach (runtime/prop_reach.h): usable exactly when some safe floor
// state offers a bridge in (World::prop_distance 0); bridges in that all
// start on forbidden cells, and a use probability of 0, are named.
TEST(prop_reach_names_props_no_one_can_use) {
  int seat, row;
  Library lib = mp_test::props_library(&seat, &row);
  Layout L = plain_grid(4, 4);
  L.props.push_back(seat_at(seat, 2.4, 2.4));
  const PropLinks links = mp_test::seat_links(lib, L, L.props[0]);
  {
    const World w(lib, L, std::vector<PropLinks>{links});
    const PropReach r = prop_reach(w, 0);
    CHECK(r.usable() && r.problem.empty());
    CHECK(r.in_usable > 0 && r.bridges_in == r.in_usable + r.in_off_floor + r.in_forbidden + r.in_closed +
                                                 r.in_unsafe_floor + r.in_unsafe_entry);
    bool offered = false;
    for (int s = 0; s < w.tile_state_count(); ++s) offered = offered || w.prop_distance(0, s) == 0;
    CHECK(offered == r.usable());
    CHECK_THROWS(prop_reach(w, 1), "no prop 1");
  }
  Layout F = L;
  for (const Bridge& b : links.bridges)
    if (b.into_patch) F.cells[static_cast<size_t>(b.cell)].type = CellType::Forbidden;
  {
    const World w(lib, F, std::vector<PropLinks>{links});
    const PropReach r = prop_reach(w, 0);
    CHECK(!r.usable() && r.in_usable == 0 && r.in_forbidden == r.bridges_in);
    CHECK(r.problem.find("prop 'chair' cannot be reached") != std::string::npos);
    CHECK(r.problem.find("start on forbidden cells") != std::string::npos);
    for (int s = 0; s < w.tile_state_count(); ++s) CHECK(w.prop_distance(0, s) != 0);
  }
  Layout Z = L;
  Z.props[0].use_probability = 0;
  const World w(lib, Z, std::vector<PropLinks>{links});
  const PropReach r = prop_reach(w, 0);
  CHECK(!r.usable() && r.in_usable > 0 && r.problem == "prop 'chair' will never be used: its use probability is 0");
}
