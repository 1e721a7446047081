#include "tiles/portals.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"

namespace mp {

Side rotate_side(Side s, int quarter_turns) {
  return static_cast<Side>((static_cast<int>(s) + quarter_turns) % 4);
}

void rotate_in_tile(double size, int quarter_turns, double& x, double& y, double& heading) {
  for (int r = 0; r < quarter_turns; ++r) {  // (x, y) -> (size - y, x): +90 degrees about the centre
    const double nx = size - y, ny = x;
    x = nx;
    y = ny;
  }
  heading = wrap_angle(heading + quarter_turns * M_PI / 2);
}

namespace {

struct Event {
  double t;      // fraction in [0, 1) between frame k and k + 1
  int axis;      // 0: a line x = const, 1: a line y = const
  double line;   // grid coordinate of the line (relative to the offset grid)
  int dir;       // +1 moving towards +axis, -1 towards -axis
};

double fold(double v, double size) { return v - std::floor(v / size) * size; }

}  // namespace

PortalSet find_crossings(const Database& db, const GroundPath& path, const TileParams& params) {
  const double size = params.size;
  PortalSet set;
  std::vector<Event> events;
  for (int g = 0; g < params.grid_offsets; ++g) {
    const double offset = size * g / params.grid_offsets;
    for (const Take& take : db.takes) {
      for (int k = take.first_frame; k + 1 < take.first_frame + take.frame_count; ++k) {
        const double p0[2] = {path.x[k] - offset, path.y[k] - offset};
        const double p1[2] = {path.x[k + 1] - offset, path.y[k + 1] - offset};
        events.clear();
        for (int a = 0; a < 2; ++a) {
          const double c0 = std::floor(p0[a] / size), c1 = std::floor(p1[a] / size);
          if (c0 == c1) continue;
          const int dir = c1 > c0 ? 1 : -1;
          // Lines crossed: (c0 + 1) .. c1 going up, c0 .. (c1 + 1) going down.
          for (double c = dir > 0 ? c0 + 1 : c0; dir > 0 ? c <= c1 : c >= c1 + 1; c += dir) {
            const double line = c * size;
            events.push_back({(line - p0[a]) / (p1[a] - p0[a]), a, line, dir});
          }
        }
        std::sort(events.begin(), events.end(), [](const Event& a, const Event& b) { return a.t < b.t; });
        for (const Event& e : events) {
          const double px = p0[0] + e.t * (p1[0] - p0[0]);
          const double py = p0[1] + e.t * (p1[1] - p0[1]);
          // Position along the crossed line, folded into the tile.
          const double along = fold(e.axis == 0 ? py : px, size);
          if (along < params.corner_margin || along > size - params.corner_margin) continue;
          PortalSeed exit, entry;
          if (e.axis == 0) {
            exit.side = e.dir > 0 ? Side::East : Side::West;
            exit.x = e.dir > 0 ? size : 0.0;
            exit.y = along;
            entry.x = size - exit.x;
            entry.y = along;
          } else {
            exit.side = e.dir > 0 ? Side::North : Side::South;
            exit.y = e.dir > 0 ? size : 0.0;
            exit.x = along;
            entry.y = size - exit.y;
            entry.x = along;
          }
          entry.side = opposite(exit.side);
          const double yaw = path.yaw[k] + e.t * (path.yaw[k + 1] - path.yaw[k]);
          exit.heading = entry.heading = wrap_angle(yaw);
          exit.time = entry.time = k + e.t;
          exit.frame = entry.frame = e.t < 0.5 ? k : k + 1;
          set.exits.push_back(exit);
          set.entries.push_back(entry);
        }
      }
    }
  }
  set.base_count = static_cast<int>(set.entries.size());
  return set;
}

void add_symmetric_copies(PortalSet& set, double size) {
  const int n = set.base_count;
  require(static_cast<int>(set.entries.size()) == n, "symmetric copies: already added");
  for (int r = 1; r < 4; ++r) {
    for (int i = 0; i < n; ++i) {
      for (auto* list : {&set.entries, &set.exits}) {
        PortalSeed p = (*list)[i];
        rotate_in_tile(size, r, p.x, p.y, p.heading);
        p.side = rotate_side(p.side, r);
        p.rotation = r;
        list->push_back(p);
      }
    }
  }
}

}  // namespace mp
