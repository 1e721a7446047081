// connect_prop's first phase (connect_floor.h block_tile_connections): the
// floor tile connections a placed prop blocks.
#include <algorithm>
#include <cmath>
#include <string>

#include "common/error.h"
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

// The farthest joint reach of the frames a tile plays (walk frames reach
// less than the prop's own climbing frames).
double tile_reach(const Patch& tile, const TileIndex& ix, const JointClearance& body, int F) {
  double reach = 0;
  for (std::int32_t f : ix.frames()) {
    if (f >= F) fail("connect: tile '" + tile.name + "' sample frame " + std::to_string(f) + " outside the library motion");
    if (f >= 0) reach = std::max(reach, body.reach(f));
  }
  return reach;
}

// One cell against one solid: pass 0 tests the pelvis path (cheap, blocks
// most), pass 1 the joints of the connections still open that pass within
// joint reach. Marks hit[connection].
struct CellPass {
  const TileIndex& ix;
  const Patch& tile;
  const JointClearance& body;
  double ox, oy, clearance, clear2, grown, tile_joint_reach;
  int F;
  std::vector<char>& hit;
  std::vector<double>& leg_reach;  // per frame: body.reach_at_box_heights, -1 not yet

  void run(const PlacedSolid& sol, int pass) const {
    constexpr double half = 0.5 * TileIndex::kBin;
    const double grow = pass == 0 ? clearance : tile_joint_reach;
    Bounds b;
    sol.bounds(grow, b.lx, b.ly, b.hx, b.hy);
    const double far = grow + half * std::sqrt(2.0);
    // Per bin: wholly inside the grown solid (convex, so its four corners
    // inside suffice) -> every sample blocks; wholly outside (centre farther
    // than the growth + half diagonal) -> none; else test each sample.
    ix.for_each_bin(b.lx - ox, b.ly - oy, b.hx - ox, b.hy - oy, [&](const TileIndex::Bin& bin) {
      if (!bin.border) {
        const double cx = ox + bin.x0 + half, cy = oy + bin.y0 + half;
        if (sol.distance2(cx, cy) > far * far) return;
        if (pass == 0 && sol.distance2(cx - half, cy - half) <= clear2 && sol.distance2(cx + half, cy - half) <= clear2 &&
            sol.distance2(cx - half, cy + half) <= clear2 && sol.distance2(cx + half, cy + half) <= clear2) {
          for (std::int32_t i = 0; i < bin.conn_count; ++i) hit[static_cast<size_t>(bin.conns[i])] = 1;
          return;
        }
      }
      if (pass == 1 && all_blocked(bin)) return;
      for (std::int32_t i = 0; i < bin.count; ++i) test_sample(sol, bin, i, pass);
    });
  }

  bool all_blocked(const TileIndex::Bin& bin) const {
    for (std::int32_t i = 0; i < bin.conn_count; ++i)
      if (!hit[static_cast<size_t>(bin.conns[i])]) return false;
    return true;
  }

  void test_sample(const PlacedSolid& sol, const TileIndex::Bin& bin, std::int32_t i, int pass) const {
    const TileIndex::Rec& rec = bin.recs[i];
    char& h = hit[static_cast<size_t>(rec.conn)];
    if (h) return;
    const double X = ox + bin.xy[2 * i], Y = oy + bin.xy[2 * i + 1];
    const double d2 = sol.distance2(X, Y);
    if (pass == 0) {
      if (d2 <= clear2) h = 1;
      return;
    }
    if (d2 > tile_joint_reach * tile_joint_reach) return;
    if (rec.frame < 0 || rec.frame >= F)  // (the message only built on failure: this runs per sample)
      fail("connect: tile '" + tile.name + "' sample frame " + std::to_string(rec.frame) + " outside the library motion");
    // Only joints at the boxes' heights can be inside one: their reach
    // (the legs', for a low box) bounds where the body can touch, so most
    // samples near a low solid skip the joint test. (+1e-9 m: rounding;
    // the test stays a bound, never tighter than the joints allow.)
    double& lr = leg_reach[static_cast<size_t>(rec.frame)];
    if (lr < 0) lr = body.reach_at_box_heights(rec.frame);
    const double rr = std::min(body.reach(rec.frame), lr + 1e-9) + grown;
    if (d2 <= rr * rr && !body.clear(rec.frame, X, Y, rec.yaw)) h = 1;
  }
};

}  // namespace

void block_tile_connections(Floor& floor, const PlacedProp& prop, const JointClearance& body,
                            const ConnectParams& params, PropLinks& out) {
  const int F = floor.lib().motion.frame_count();
  // A tile sample farther from a footprint than its frame's joint reach +
  // joint_clearance cannot touch it. (A joint inside a box grown by
  // joint_clearance is at most joint_clearance * sqrt(2) from its
  // footprint: at a corner.)
  const double grown = params.joint_clearance * std::sqrt(2.0);
  const double reach_all = std::max(params.clearance, body.max_reach() + grown);
  const std::vector<char> near = cells_near_solids(floor, prop, reach_all);
  std::vector<char> hit;
  std::vector<double> leg_reach(static_cast<size_t>(F), -1.0);
  // Cell by cell in index order, so the output comes sorted.
  for (int cell = 0; cell < static_cast<int>(near.size()); ++cell) {
    if (!near[static_cast<size_t>(cell)] || !floor.present(cell)) continue;
    const Patch& tile = floor.tile(cell);
    const TileIndex& ix = floor.index(cell);
    hit.assign(tile.connections.size(), 0);
    const CellPass cp{ix,
                      tile,
                      body,
                      floor.cell_x(cell),
                      floor.cell_y(cell),
                      params.clearance,
                      params.clearance * params.clearance,
                      grown,
                      tile_reach(tile, ix, body, F) + grown,
                      F,
                      hit,
                      leg_reach};
    for (int pass = 0; pass < 2; ++pass) {
      if (pass == 1 && body.empty()) break;
      for (const PlacedSolid& sol : prop.solids) cp.run(sol, pass);
    }
    for (size_t k = 0; k < hit.size(); ++k)
      if (hit[k]) {
        out.blocked_cell.push_back(cell);
        out.blocked_conn.push_back(static_cast<std::int32_t>(k));
      }
  }
}

}  // namespace mp::props
