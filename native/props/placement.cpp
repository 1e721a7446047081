#include "props/placement.h"

#include <algorithm>
#include <cmath>

#include "tiles/ground_path.h"
#include "common/error.h"

namespace mp::props {

PlacementResult place_prop(const Patch& tile, const Patch& prop, const PropPlacement& at, const TileGrid& g,
                           const PlacementParams& p) {
  require(g.size > 0 && g.cols >= 1 && g.rows >= 1, "place prop: the tile grid needs size > 0 and cells");
  require(p.reach > 0 && p.max_turn >= 0, "place prop: reach must be > 0 and max_turn >= 0");
  require(std::isfinite(at.x) && std::isfinite(at.y) && std::isfinite(at.yaw), "place prop: placement not finite");
  PlacementResult out;
  const double c = std::cos(at.yaw), s = std::sin(at.yaw);
  auto to_world = [&](double x, double y, double& X, double& Y) {
    X = at.x + c * x - s * y;
    Y = at.y + s * x + c * y;
  };
  auto to_patch = [&](double X, double Y, double& x, double& y) {
    const double dx = X - at.x, dy = Y - at.y;
    x = c * dx + s * dy;
    y = -s * dx + c * dy;
  };
  // World bounds of the patch box grown by the reach: the cells to visit.
  double lo_x = 1e300, hi_x = -1e300, lo_y = 1e300, hi_y = -1e300;
  for (double u : {0.0, static_cast<double>(prop.size_x)})
    for (double v : {0.0, static_cast<double>(prop.size_y)}) {
      double X, Y;
      to_world(u, v, X, Y);
      lo_x = std::min(lo_x, X);
      hi_x = std::max(hi_x, X);
      lo_y = std::min(lo_y, Y);
      hi_y = std::max(hi_y, Y);
    }
  const int c0 = std::max(0, static_cast<int>(std::floor((lo_x - p.reach - g.ox) / g.size)));
  const int c1 = std::min(g.cols - 1, static_cast<int>(std::floor((hi_x + p.reach - g.ox) / g.size)));
  const int r0 = std::max(0, static_cast<int>(std::floor((lo_y - p.reach - g.oy) / g.size)));
  const int r1 = std::min(g.rows - 1, static_cast<int>(std::floor((hi_y + p.reach - g.oy) / g.size)));
  // Patch portals in the world.
  struct W {
    double x, y, h;
  };
  std::vector<W> pin, pout;
  for (const Portal& q : prop.entries) {
    W w;
    to_world(q.x, q.y, w.x, w.y);
    w.h = q.heading + at.yaw;
    pin.push_back(w);
  }
  for (const Portal& q : prop.exits) {
    W w;
    to_world(q.x, q.y, w.x, w.y);
    w.h = q.heading + at.yaw;
    pout.push_back(w);
  }
  const float sx = prop.size_x, sy = prop.size_y;
  struct Bounds {
    float x0, x1, y0, y1;
  };
  std::vector<Bounds> bounds;  // per tile connection, computed on first use
  for (int r = r0; r <= r1; ++r)
    for (int col = c0; col <= c1; ++col) {
      ++out.cells_touched;
      const int cell = r * g.cols + col;
      const double ox = g.ox + col * g.size, oy = g.oy + r * g.size;
      // Facing pairs: the second portal lies ahead of the first, within reach.
      auto pair_up = [&](double ax, double ay, double ah, double bx, double by, double bh, bool into, int tp, int pp) {
        const double dx = bx - ax, dy = by - ay, d = std::hypot(dx, dy);
        if (d > p.reach) return;
        const double dir = std::atan2(dy, dx);
        const double turn = d > 1e-6 ? std::max(std::abs(mp::wrap_angle(dir - ah)), std::abs(mp::wrap_angle(bh - dir)))
                                     : std::abs(mp::wrap_angle(bh - ah));
        if (turn > p.max_turn) return;
        out.pairs.push_back({cell, into, tp, pp, static_cast<float>(d), static_cast<float>(turn)});
      };
      for (size_t x = 0; x < tile.exits.size(); ++x) {
        const Portal& q = tile.exits[x];
        for (size_t e = 0; e < pin.size(); ++e)
          pair_up(ox + q.x, oy + q.y, q.heading, pin[e].x, pin[e].y, pin[e].h, true, static_cast<int>(x),
                  static_cast<int>(e));
      }
      for (size_t e = 0; e < tile.entries.size(); ++e) {
        const Portal& q = tile.entries[e];
        for (size_t x = 0; x < pout.size(); ++x)
          pair_up(pout[x].x, pout[x].y, pout[x].h, ox + q.x, oy + q.y, q.heading, false, static_cast<int>(e),
                  static_cast<int>(x));
      }
      // Blocked connections: any root sample inside the patch box. Only
      // cells meeting the patch box's bounds can hold one; connections
      // whose sample bounds miss those bounds are skipped.
      const double m = 0.05;  // samples may graze outside their tile [m]
      if (ox > hi_x + m || ox + g.size < lo_x - m || oy > hi_y + m || oy + g.size < lo_y - m) continue;
      if (bounds.empty()) {
        bounds.resize(tile.connections.size());
        for (size_t k = 0; k < tile.connections.size(); ++k) {
          const Connection& cn = tile.connections[k];
          Bounds b{1e30f, -1e30f, 1e30f, -1e30f};
          for (int i = cn.first_sample; i < cn.first_sample + cn.sample_count; ++i) {
            const RootSample& rs = tile.samples[static_cast<size_t>(i)];
            b.x0 = std::min(b.x0, rs.x);
            b.x1 = std::max(b.x1, rs.x);
            b.y0 = std::min(b.y0, rs.y);
            b.y1 = std::max(b.y1, rs.y);
          }
          bounds[k] = b;
        }
      }
      for (size_t k = 0; k < tile.connections.size(); ++k) {
        const Connection& cn = tile.connections[k];
        const Bounds& b = bounds[k];
        if (ox + b.x0 > hi_x || ox + b.x1 < lo_x || oy + b.y0 > hi_y || oy + b.y1 < lo_y) continue;
        for (int i = cn.first_sample; i < cn.first_sample + cn.sample_count; ++i) {
          const RootSample& rs = tile.samples[static_cast<size_t>(i)];
          double u, v;
          to_patch(ox + rs.x, oy + rs.y, u, v);
          if (u >= 0 && u <= sx && v >= 0 && v <= sy) {
            out.blocked_cell.push_back(cell);
            out.blocked_connection.push_back(static_cast<int>(k));
            break;
          }
        }
      }
    }
  return out;
}

}  // namespace mp::props
