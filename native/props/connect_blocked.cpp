// connect_prop's first phase (connect_floor.h block_tile_connections): the
// floor tile connections a placed prop blocks.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <memory>
#include <string>
#include <utility>

#include "common/error.h"
#include "common/parallel.h"
#include "props/connect_floor.h"

namespace mp::props {

namespace {

struct Bounds {
  double lx, ly, hx, hy;
};

// The cells a solid grown by `reach` (plus the index's stray margin) meets.
std::vector<char> cells_near_solids(const Floor& floor, const PlacedProp& prop, double reach) {
  std::vector<char> near(floor.layout().cells.size(), 0);
  for (const PlacedSolid& sol : prop.solids) {
    Bounds b;
    sol.bounds(reach, b.lx, b.ly, b.hx, b.hy);
    int i0, i1, j0, j1;
    floor.cells_near(b.lx, b.ly, b.hx, b.hy, TileIndex::kMargin, i0, i1, j0, j1);
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) near[static_cast<size_t>(floor.layout().index(i, j))] = 1;
  }
  return near;
}

// Per frame: its joints at the boxes' heights (JointClearance::at_heights,
// kept in the caller's ConnectCache), the only ones the joint pass tests.
struct HeightMemo {
  const JointsAtHeights& table;
  const JointClearance::AtHeights& get(int f) const { return table.frames[static_cast<size_t>(f)]; }
  const std::int32_t* joints() const { return table.joints.data(); }
  double reach(int f) const { return table.search_reach(f); }
};

// The farthest the joint pass looks over the frames a tile plays: no
// sample of the tile farther than this (+ joint_clearance) from a solid can
// touch it. Low boxes meet only the legs, which reach far less than the arms.
double tile_reach(const Patch& tile, const TileIndex& ix, int F, const HeightMemo& memo) {
  double reach = 0;
  for (std::int32_t f : ix.frames()) {
    if (f >= F) fail("connect: tile '" + tile.name + "' sample frame " + std::to_string(f) + " outside the library motion");
    if (f >= 0) reach = std::max(reach, memo.reach(f));
  }
  return reach;
}

// Per connection of one cell: blocked yet? Shared by the tasks of its joint
// pass (relaxed atomics: a flag only ever goes from 0 to 1, and the set of
// connections blocked at the end is the same whichever task sets a flag or
// sees it set first; a task that sees it skips that connection's samples).
class Hits {
 public:
  explicit Hits(size_t n) : n_(n), flags_(new std::atomic<char>[n]()) {}
  size_t size() const { return n_; }
  bool operator[](size_t k) const { return flags_[k].load(std::memory_order_relaxed) != 0; }
  void set(size_t k) const { flags_[k].store(1, std::memory_order_relaxed); }

 private:
  size_t n_;
  std::unique_ptr<std::atomic<char>[]> flags_;
};

// The joint pass of one cell is cut into this many tasks, its rows of bins
// dealt out in turn (row r to task r mod kRowGroups), so the threads share
// a cell wherever in it the solid lies.
constexpr int kRowGroups = 4;

// One cell against one solid: pass 0 tests the pelvis path (cheap, blocks
// most), pass 1 the joints of the connections still open that pass within
// joint reach (of the rows `row % rows == row_group`). Marks hit[connection].
struct CellPass {
  const TileIndex& ix;
  ReachClasses* reach;  // null when there is no joint pass (no boxes)
  const Patch& tile;
  const JointClearance& body;
  double ox, oy, clearance, clear2, grown, tile_joint_reach;
  int F;
  const Hits& hit;
  const HeightMemo& memo;

  static constexpr double kHalf = 0.5 * TileIndex::kBin;

  // f(bin) for every bin (of the rows `row % rows == row_group`) that can
  // hold a sample within `grow` of the solid: a border bin, or one whose
  // centre lies within the growth + its half diagonal.
  template <class F>
  void for_each_bin_near(const PlacedSolid& sol, double grow, int rows, int row_group, F&& f) const {
    Bounds b;
    sol.bounds(grow, b.lx, b.ly, b.hx, b.hy);
    const double far = grow + kHalf * std::sqrt(2.0);
    ix.for_each_bin(b.lx - ox, b.ly - oy, b.hx - ox, b.hy - oy, [&](const TileIndex::Bin& bin) {
      if (bin.row % rows != row_group) return;
      if (!bin.border && sol.distance2(ox + bin.x0 + kHalf, oy + bin.y0 + kHalf) > far * far) return;
      f(bin);
    });
  }

  // Pass 1 reads the reach classes of the bins near the solid: classes
  // those not classed yet (on the calling thread, before the tasks read them).
  void prepare_joint_bins(const PlacedSolid& sol) const {
    for_each_bin_near(sol, tile_joint_reach, 1, 0, [&](const TileIndex::Bin& bin) { reach->prepare(bin); });
  }

  // Solid `si` of the prop (its box is body's box si).
  void run(const PlacedSolid& sol, size_t si, int pass, int rows = 1, int row_group = 0) const {
    constexpr double half = kHalf;
    // Per bin: wholly inside the grown solid (convex, so its four corners
    // inside suffice) -> every sample blocks; wholly outside (centre farther
    // than the growth + half diagonal) -> none; else test each sample.
    for_each_bin_near(sol, pass == 0 ? clearance : tile_joint_reach, rows, row_group, [&](const TileIndex::Bin& bin) {
      const double cx = ox + bin.x0 + half, cy = oy + bin.y0 + half;
      if (pass == 0) {
        if (!bin.border && sol.distance2(cx - half, cy - half) <= clear2 && sol.distance2(cx + half, cy - half) <= clear2 &&
            sol.distance2(cx - half, cy + half) <= clear2 && sol.distance2(cx + half, cy + half) <= clear2) {
          for (std::int32_t i = 0; i < bin.conn_count; ++i) hit.set(static_cast<size_t>(bin.conns[i]));
          return;
        }
        for (std::int32_t i = 0; i < bin.count; ++i) test_pelvis(sol, bin, i);
        return;
      }
      if (all_blocked(bin)) return;
      // No point of the bin is nearer the footprint than this (its centre's
      // distance less its half diagonal; -1e-9 m: rounding): a sample whose
      // frame cannot reach that far is skipped before its distance is taken.
      const double nearest = bin.border ? -1.0 : std::sqrt(sol.distance2(cx, cy)) - half * std::sqrt(2.0) - 1e-9;
      // A record of a class below `need` would fail its own reach test in
      // test_joints: only the class byte is read for it.
      const int need = ReachClasses::first_reaching(nearest, grown);
      if (reach->top(bin) < need) return;
      const std::uint8_t* classes = reach->of(bin);
      for (std::int32_t i = 0; i < bin.count; ++i)
        if (classes[i] >= need) test_joints(sol, si, bin, i, nearest);
    });
  }

  bool all_blocked(const TileIndex::Bin& bin) const {
    for (std::int32_t i = 0; i < bin.conn_count; ++i)
      if (!hit[static_cast<size_t>(bin.conns[i])]) return false;
    return true;
  }

  void test_pelvis(const PlacedSolid& sol, const TileIndex::Bin& bin, std::int32_t i) const {
    const auto k = static_cast<size_t>(bin.recs[i].conn);
    if (!hit[k] && sol.distance2(ox + bin.xy[2 * i], oy + bin.xy[2 * i + 1]) <= clear2) hit.set(k);
  }

  void test_joints(const PlacedSolid& sol, size_t si, const TileIndex::Bin& bin, std::int32_t i, double nearest) const {
    const TileIndex::Rec& rec = bin.recs[i];
    const auto k = static_cast<size_t>(rec.conn);
    if (hit[k]) return;
    // Only joints at the boxes' heights can be inside one: their reach
    // bounds where the body can touch, so most samples near a low solid
    // skip the joint test. (A frame outside the motion is an error when
    // its sample lies within the tile's joint reach, checked below.)
    const bool known = rec.frame >= 0 && rec.frame < F;
    const double rr = known ? memo.reach(rec.frame) + grown : tile_joint_reach;
    if (nearest > rr) return;
    const double X = ox + bin.xy[2 * i], Y = oy + bin.xy[2 * i + 1];
    const double d2 = sol.distance2(X, Y);
    if (d2 > tile_joint_reach * tile_joint_reach) return;
    if (!known)  // (the message only built on failure: this runs per sample)
      fail("connect: tile '" + tile.name + "' sample frame " + std::to_string(rec.frame) + " outside the library motion");
    if (d2 > rr * rr) return;
    if (!body.clear_of_box(si, rec.frame, X, Y, rec.yaw, memo.get(rec.frame), memo.joints())) hit.set(k);
  }
};

// The cells near the prop, each with its tile, its joint reach and the
// connections blocked so far.
struct CellWork {
  int cell;
  const Patch* tile;
  const TileIndex* ix;
  ReachClasses* reach;
  double joint_reach;
  Hits hit;
};

// Pass 1 of every cell as kRowGroups tasks per cell on `threads` threads,
// the tasks of a cell sharing its hits.
template <class PassOf>
void joint_pass(const std::vector<CellWork>& work, const PlacedProp& prop, int threads, const PassOf& pass_of) {
  if (work.empty()) return;
  parallel_tasks(threads, static_cast<int>(work.size()) * kRowGroups, [&](int task, int) {
    const CellPass cp = pass_of(work[static_cast<size_t>(task / kRowGroups)]);
    for (size_t si = 0; si < prop.solids.size(); ++si) cp.run(prop.solids[si], si, 1, kRowGroups, task % kRowGroups);
  });
}

}  // namespace

// Pass 0 (the pelvis path) of every cell on the calling thread; pass 1 (the
// joints) as kRowGroups tasks per cell on params.threads threads. A
// connection is blocked when any pass blocks it, whichever task finds it
// first, so the answer is the one-thread answer, for any thread count.
void block_tile_connections(Floor& floor, const PlacedProp& prop, const JointClearance& body,
                            const std::shared_ptr<const JointsAtHeights>& heights_of, const ConnectParams& params,
                            PropLinks& out) {
  const JointsAtHeights& heights = *heights_of;
  const int F = floor.lib().motion.frame_count();
  // A tile sample farther from a footprint than its frame's joint reach +
  // joint_clearance cannot touch it. (A joint inside a box grown by
  // joint_clearance is at most joint_clearance * sqrt(2) from its
  // footprint: at a corner.)
  const double grown = params.joint_clearance * std::sqrt(2.0);
  const double reach_all = std::max(params.clearance, body.max_reach() + grown);
  const std::vector<char> near = cells_near_solids(floor, prop, reach_all);
  require(heights.table == &body.table() && heights.low_z == body.low_z() && heights.high_z == body.high_z() &&
              heights.frames.size() == static_cast<size_t>(F),
          "connect: joints at heights made for another table or boxes");
  const HeightMemo memo{heights};
  auto pass_of = [&](const CellWork& w) {
    return CellPass{*w.ix,
                    w.reach,
                    *w.tile,
                    body,
                    floor.cell_x(w.cell),
                    floor.cell_y(w.cell),
                    params.clearance,
                    params.clearance * params.clearance,
                    grown,
                    w.joint_reach,
                    F,
                    w.hit,
                    memo};
  };
  // Per tile (cells share tiles): the joint pass's reach over its frames.
  std::vector<std::pair<const TileIndex*, double>> reach_of;
  // Cell by cell in index order, so the output comes sorted.
  std::vector<CellWork> work;
  for (int cell = 0; cell < static_cast<int>(near.size()); ++cell) {
    if (!near[static_cast<size_t>(cell)] || !floor.present(cell)) continue;
    const Patch& tile = floor.tile(cell);
    const TileIndex& ix = floor.index(cell);
    auto known = std::find_if(reach_of.begin(), reach_of.end(), [&](const auto& r) { return r.first == &ix; });
    if (known == reach_of.end()) known = reach_of.insert(reach_of.end(), {&ix, tile_reach(tile, ix, F, memo)});
    ReachClasses* reach = body.empty() ? nullptr : &floor.reach_classes(cell, heights_of);
    work.push_back({cell, &tile, &ix, reach, known->second + grown,
                    Hits(tile.connections.size())});
    const CellPass cp = pass_of(work.back());
    for (size_t si = 0; si < prop.solids.size(); ++si) {
      cp.run(prop.solids[si], si, 0);
      if (reach) cp.prepare_joint_bins(prop.solids[si]);
    }
  }
  if (!body.empty()) joint_pass(work, prop, thread_count(params.threads), pass_of);
  for (const CellWork& w : work)
    for (size_t k = 0; k < w.hit.size(); ++k)
      if (w.hit[k]) {
        out.blocked_cell.push_back(w.cell);
        out.blocked_conn.push_back(static_cast<std::int32_t>(k));
      }
}

}  // namespace mp::props
