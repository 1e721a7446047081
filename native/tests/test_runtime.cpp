// Crowd runtime on a synthetic library: tables, planning guarantees,
// determinism, repainting and smoothing.
#include <cstring>

#include "check.h"
#include "common/error.h"
#include "runtime/crowd.h"
#include "runtime/world.h"
#include "runtime_synthetic.h"

using namespace mp;

namespace {

Layout grid(int w, int h, const char* rows = nullptr) {
  // rows: h strings of w chars, top row first: '.' walkable, 'x' forbidden, ' ' empty
  Layout l;
  l.width = w;
  l.height = h;
  l.cells.resize(static_cast<size_t>(w * h));
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      char ch = rows ? rows[(h - 1 - j) * (w + 1) + i] : '.';
      Cell& c = l.at(i, j);
      c.type = ch == '.' ? CellType::Walkable : ch == 'x' ? CellType::Forbidden : CellType::Empty;
      c.patch = c.type == CellType::Empty ? -1 : 0;
    }
  return l;
}

}  // namespace

TEST(synthetic_library_is_complete) {
  Library lib = mp_test::synthetic_library();
  CHECK(lib.patches[0].connections.size() >= 60);
  World w(lib, grid(3, 3));
  CHECK(w.mask(w.layout().index(1, 1)) == 15);
  CHECK(w.mask(w.layout().index(0, 0)) == (2 | 4));  // east + north
  CHECK(w.safe_state_count() > 0);
}

TEST(masks_follow_present_neighbours) {
  Library lib = mp_test::synthetic_library();
  World w(lib, grid(3, 1, "... "));
  CHECK(w.mask(0) == 2);
  CHECK(w.mask(1) == (2 | 8));
  // a cell whose tile cannot serve its kind is an error naming it
  lib.patches[0].complete_masks = 0xFFFE & ~(1 << 2);
  CHECK_THROWS(World(lib, grid(3, 1, "... ")), "cell (0, 0)");
}

TEST(bad_layouts) {
  Library lib = mp_test::synthetic_library();
  CHECK_THROWS(World(lib, grid(3, 1, "   ")), "no walkable cell");
  Layout l = grid(2, 2);
  l.cells.pop_back();
  CHECK_THROWS(World(lib, l), "needs 4 cells");
  l = grid(2, 2);
  l.at(1, 1).patch = 7;
  CHECK_THROWS(World(lib, l), "tile index 7");
  CHECK_THROWS(World(lib, grid(3, 1, ". .")), "no present neighbour");
  CrowdParams p;
  p.behaviour = Behaviour::Goal;
  p.goal_cell = 2;  // forbidden
  CHECK_THROWS(Crowd(lib, grid(3, 1, "..x"), p), "goal unreachable");
}

TEST(wander_never_dead_ends_or_enters_forbidden) {
  Library lib = mp_test::synthetic_library();
  Layout l = grid(6, 5,
                  "..... \n"
                  ".xx...\n"
                  "..x.. \n"
                  " .... \n"
                  "......");
  CrowdParams p;
  p.characters = 12;
  p.seed = 7;
  Crowd crowd(lib, l, p);
  const int F = 1500;
  std::vector<float> roots(static_cast<size_t>(12 * F * 3));
  crowd.step(F, nullptr, roots.data());
  const CrowdStats& s = crowd.stats();
  CHECK(s.dead_ends == 0);
  CHECK(s.forbidden_entries == 0);
  CHECK(s.forbidden_character_frames == 0);
  CHECK(s.junctions > 12 * F / 60);
  // roots move smoothly (no teleport between frames)
  double worst = 0;
  for (int k = 0; k < 12; ++k)
    for (int f = 1; f < F; ++f) {
      const float* a = &roots[static_cast<size_t>((k * F + f - 1) * 3)];
      const float* b = a + 3;
      worst = std::max(worst, std::hypot(double(b[0] - a[0]), double(b[1] - a[1])));
    }
  CHECK(worst < 0.08);
}

TEST(deterministic_and_thread_independent) {
  Library lib = mp_test::synthetic_library();
  Layout l = grid(5, 5);
  CrowdParams p;
  p.characters = 9;
  p.seed = 42;
  const int F = 400, J = lib.motion.skeleton.size();
  std::vector<float> r1(static_cast<size_t>(9 * F * J * 4)), r2 = r1, r3 = r1, p1(9 * F * 3), p2 = p1, p3 = p1;
  Crowd a(lib, l, p), b(lib, l, p);
  a.step(F, r1.data(), p1.data());
  b.step(F / 2, r2.data(), p2.data());  // two halves = one whole
  std::vector<float> r2b(r2.size()), p2b(p2.size());
  b.step(F / 2, r2b.data(), p2b.data());
  bool same = true;
  for (int k = 0; k < 9; ++k)
    for (int f = 0; f < F; ++f) {
      const float* x = &r1[static_cast<size_t>((k * F + f) * J * 4)];
      const float* y = f < F / 2 ? &r2[static_cast<size_t>((k * (F / 2) + f) * J * 4)]
                                 : &r2b[static_cast<size_t>((k * (F / 2) + f - F / 2) * J * 4)];
      same = same && std::memcmp(x, y, sizeof(float) * J * 4) == 0;
    }
  CHECK(same);
  p.threads = 2;
  Crowd c(lib, l, p);
  c.step(F, r3.data(), p3.data());
  CHECK(std::memcmp(r1.data(), r3.data(), r1.size() * sizeof(float)) == 0);
  CHECK(std::memcmp(p1.data(), p3.data(), p1.size() * sizeof(float)) == 0);
  CHECK(a.stats().output.step.total == c.stats().output.step.total);
  CHECK(a.stats().output.slide.sum_nano == c.stats().output.slide.sum_nano);
  p.seed = 43;
  Crowd d(lib, l, p);
  d.step(F, r3.data(), p3.data());
  CHECK(std::memcmp(r1.data(), r3.data(), r1.size() * sizeof(float)) != 0);
}

TEST(goal_is_reached) {
  Library lib = mp_test::synthetic_library();
  Layout l = grid(8, 6);
  CrowdParams p;
  p.characters = 10;
  p.behaviour = Behaviour::Goal;
  p.goal_cell = l.index(7, 5);
  p.spawn_cells = {l.index(0, 0)};
  Crowd crowd(lib, l, p);
  crowd.step(30 * 40, nullptr, nullptr);
  CHECK(crowd.stats().goal_reached == 10);
}

TEST(repaint_forbidden_is_left_and_empty_is_deferred) {
  Library lib = mp_test::synthetic_library();
  Layout l = grid(6, 6);
  CrowdParams p;
  p.characters = 20;
  p.seed = 3;
  Crowd crowd(lib, l, p);
  crowd.step(60, nullptr, nullptr);
  // paint a band forbidden under characters, and empty a cell somebody is in
  for (int i = 0; i < 6; ++i) crowd.repaint(i, 2, CellType::Forbidden);
  const int occupied_cell = crowd.character_cell(0);
  crowd.repaint(occupied_cell % 6, occupied_cell / 6, CellType::Empty);
  CHECK(crowd.world().effective(occupied_cell) != CellType::Empty);  // kept until vacated
  const auto before = crowd.stats().forbidden_character_frames;
  crowd.step(30 * 20, nullptr, nullptr);
  CHECK(crowd.stats().dead_ends == 0);
  // after a while nobody is on forbidden or emptied ground any more
  const auto mid = crowd.stats().forbidden_character_frames;
  crowd.step(30 * 20, nullptr, nullptr);
  CHECK(crowd.stats().forbidden_character_frames == mid);
  CHECK(mid >= before);
  CHECK(crowd.world().effective(occupied_cell) == CellType::Empty || crowd.world().requested(occupied_cell) != CellType::Empty);
  for (int k = 0; k < 20; ++k) CHECK(crowd.world().effective(crowd.character_cell(k)) == CellType::Walkable);
  CHECK_THROWS(crowd.repaint(9, 9, CellType::Walkable), "outside");
}

TEST(avoidance_reduces_close_encounters) {
  Library lib = mp_test::synthetic_library();
  Layout l = grid(4, 4);
  CrowdParams p;
  p.characters = 24;
  p.seed = 11;
  p.measure = false;
  Crowd on(lib, l, p);
  on.step(30 * 30, nullptr, nullptr);
  p.avoidance_radius = 0;
  Crowd off(lib, l, p);
  off.step(30 * 30, nullptr, nullptr);
  std::fprintf(stderr, "close encounters: avoidance on %lld, off %lld; min distance %.3f vs %.3f\n",
               (long long)on.stats().close_encounters, (long long)off.stats().close_encounters, on.stats().min_distance,
               off.stats().min_distance);
  CHECK(on.stats().close_encounters * 2 < off.stats().close_encounters);
}

TEST(smoothing_hides_junction_pops) {
  Library lib = mp_test::synthetic_library();
  Layout l = grid(5, 5);
  CrowdParams p;
  p.characters = 6;
  Crowd smooth(lib, l, p);
  smooth.step(30 * 30, nullptr, nullptr);
  p.blend_halflife = 0;
  Crowd raw(lib, l, p);
  raw.step(30 * 30, nullptr, nullptr);
  const double s = smooth.stats().output.step.percentile(0.95), r = raw.stats().output.step.percentile(0.95);
  const double src = smooth.source_stats().step.percentile(0.95);
  std::fprintf(stderr, "junction step p95: smoothed %.4f raw %.4f source %.4f m\n", s, r, src);
  CHECK(s < 0.6 * r);
  CHECK(s < 1.5 * src);
}
