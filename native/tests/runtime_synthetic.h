#pragma once
// A small synthetic library for the runtime tests: one 1.6 m walking tile
// whose connections are straight lines, quarter turns and U-turns between
// three crossing points per side, played on a 10-joint stick figure with a
// looping 32-frame gait. Connections start at scattered gait frames so
// junctions pop (what the smoothing must hide), and straight connections jump
// half way (a discontinuity inside a connection).
#include <cmath>
#include <cstdint>

#include "library/layout.h"
#include "library/patch.h"
#include "stick_figure.h"

namespace mp_test {

inline mp::Library synthetic_library(float size = 1.6f, bool pops = true) {
  using namespace mp;
  Library lib;
  const int F = 64, period = 32;
  lib.motion = stick_figure_gait(F, period, 0, 0.02);
  const double pi = 3.14159265358979;

  Patch p;
  p.name = "synthetic_walk";
  p.kind = PatchKind::Tile;
  p.motion_type = "walk";
  p.size_x = p.size_y = size;
  p.size_z = 2;
  const float pts[3] = {size * 0.25f, size * 0.5f, size * 0.75f};
  // Portal on side s at offset a along the side's running direction.
  auto place = [&](int s, float a, float& x, float& y) {
    switch (s) {
      case 0: x = a; y = 0; break;          // south, runs +X
      case 1: x = size; y = a; break;       // east, runs +Y
      case 2: x = size - a; y = size; break;  // north, runs -X
      default: x = 0; y = size - a; break;  // west, runs -Y
    }
  };
  const float inward[4] = {static_cast<float>(pi / 2), static_cast<float>(pi), static_cast<float>(-pi / 2), 0.f};
  for (int s = 0; s < 4; ++s)
    for (int a = 0; a < 3; ++a) {
      Portal e;
      e.side = static_cast<Side>(s);
      place(s, pts[a], e.x, e.y);
      e.heading = inward[s];
      p.entries.push_back(e);
    }
  for (int s = 0; s < 4; ++s)
    for (int a = 0; a < 3; ++a) {
      Portal x;
      x.side = static_cast<Side>(s);
      place(s, pts[a], x.x, x.y);
      x.heading = inward[s] + static_cast<float>(pi);
      // The neighbour's entry at the same point is on the opposite side,
      // whose running direction is reversed: offset a -> 2 - a.
      x.partner = ((s + 2) % 4) * 3 + (2 - a);
      p.exits.push_back(x);
    }
  std::uint32_t h = 12345;
  auto rnd = [&]() { h = h * 1664525u + 1013904223u; return h >> 8; };
  const float step = 1.25f / 30.f;  // walking speed 1.25 m/s
  for (int e = 0; e < 12; ++e)
    for (int x = 0; x < 12; ++x) {
      const Portal& en = p.entries[static_cast<size_t>(e)];
      const Portal& ex = p.exits[static_cast<size_t>(x)];
      // Path: a circular arc (or line) leaving en along its heading and
      // reaching ex along its heading, if such an arc exists.
      const double dx = ex.x - en.x, dy = ex.y - en.y;
      const double c = std::cos(en.heading), s = std::sin(en.heading);
      const double fwd = dx * c + dy * s, left = -dx * s + dy * c;
      double turn = std::remainder(ex.heading - en.heading, 2 * pi);
      double length;
      bool line = false;
      if (std::abs(turn) < 1e-4) {
        if (std::abs(left) > 1e-4 || fwd <= 0) continue;
        line = true;
        length = fwd;
      } else {
        if (std::abs(std::abs(turn) - pi) < 1e-4) turn = left > 0 ? pi : -pi;  // U-turn towards the exit
        // Arc of radius R turning by `turn`: end = R*(sin t, 1 - cos t) (left turns).
        const double R = (turn > 0 ? 1 : -1) * left / (1 - std::cos(turn));
        if (R <= 0.05 || std::abs(R * std::sin(std::abs(turn)) - fwd) > 1e-3) continue;
        length = R * std::abs(turn);
      }
      Connection cn;
      cn.entry = e;
      cn.exit = x;
      cn.first_sample = static_cast<int>(p.samples.size());
      const int n = std::max(2, static_cast<int>(std::lround(length / step)));
      int frame = pops ? static_cast<int>(rnd() % period) : 0;
      for (int i = 0; i < n; ++i) {
        const double u = length * i / n;
        RootSample rs;
        if (line) {
          rs.x = static_cast<float>(en.x + c * u);
          rs.y = static_cast<float>(en.y + s * u);
          rs.yaw = en.heading;
        } else {
          const double R = left / (1 - std::cos(turn)) * (turn > 0 ? 1 : -1);
          const double a = u / R * (turn > 0 ? 1 : -1);
          const double lf = R * std::sin(std::abs(a)), ll = (turn > 0 ? 1 : -1) * R * (1 - std::cos(a));
          rs.x = static_cast<float>(en.x + c * lf - s * ll);
          rs.y = static_cast<float>(en.y + s * lf + c * ll);
          rs.yaw = static_cast<float>(en.heading + a);
        }
        if (line && pops && i == n / 2) {
          frame = static_cast<int>(rnd() % period);
          ++cn.jumps;
        }
        rs.frame = frame;
        frame = (frame + 1) % F;
        p.samples.push_back(rs);
      }
      cn.sample_count = n;
      p.connections.push_back(cn);
    }
  p.complete_masks = 0xFFFE;  // every entry has a U-turn, so every non-empty mask is complete
  lib.patches.push_back(p);
  return lib;
}

// A w x h layout of walkable cells of the default tile.
inline mp::Layout walkable_grid(int w, int h) {
  mp::Layout l;
  l.width = w;
  l.height = h;
  l.cells.assign(static_cast<size_t>(w) * static_cast<size_t>(h), mp::Cell{mp::CellType::Walkable, 0});
  return l;
}

// The synthetic tile with `extra` more entries, each a copy of entry 0 (a
// tile built from a lot of capture has thousands); with_connections also
// copies entry 0's connections for each.
inline mp::Library many_entry_library(int extra, bool with_connections) {
  mp::Library lib = synthetic_library();
  mp::Patch& p = lib.patches[0];
  const size_t conns = p.connections.size();
  for (int k = 0; k < extra; ++k) {
    const auto e = static_cast<std::int32_t>(p.entries.size());
    p.entries.push_back(p.entries[0]);
    if (!with_connections) continue;
    for (size_t q = 0; q < conns; ++q)
      if (p.connections[q].entry == 0) {
        mp::Connection cn = p.connections[q];
        cn.entry = e;
        p.connections.push_back(cn);
      }
  }
  return lib;
}

}  // namespace mp_test
