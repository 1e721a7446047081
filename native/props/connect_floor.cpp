#include "props/connect_floor.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"
#include "tiles/ground_path.h"

namespace mp::props {

namespace {

// Connections of a tile usable in a cell with open-side mask m (World's rule).
std::vector<char> usable_connections(const Patch& p, int m) {
  auto bit = [](Side s) { return s == Side::Face ? 0 : 1 << static_cast<int>(s); };
  const int E = static_cast<int>(p.entries.size()), X = static_cast<int>(p.exits.size());
  std::vector<char> ok(p.connections.size(), 0);
  for (size_t k = 0; k < p.connections.size(); ++k) {
    const Connection& cn = p.connections[k];
    if (!((cn.valid_masks >> m) & 1)) continue;
    if (cn.entry < 0 || cn.entry >= E || cn.exit < 0 || cn.exit >= X || cn.sample_count <= 0) continue;
    const Portal& x = p.exits[static_cast<size_t>(cn.exit)];
    if (x.partner < 0 || x.partner >= E) continue;
    if (!(bit(x.side) & m) || !(bit(p.entries[static_cast<size_t>(cn.entry)].side) & m)) continue;
    ok[k] = 1;
  }
  return ok;
}

}  // namespace

void PlacedSolid::bounds(double g, double& lx, double& ly, double& hx, double& hy) const {
  lx = ly = 1e300;
  hx = hy = -1e300;
  for (double u : {x0 - g, x1 + g})
    for (double v : {y0 - g, y1 + g}) {
      double X, Y;
      frame.to_world(u, v, X, Y);
      lx = std::min(lx, X);
      hx = std::max(hx, X);
      ly = std::min(ly, Y);
      hy = std::max(hy, Y);
    }
}

double PlacedSolid::distance2(double X, double Y) const {
  double u, v;
  frame.to_local(X, Y, u, v);
  const double du = std::max({x0 - u, 0.0, u - x1}), dv = std::max({y0 - v, 0.0, v - y1});
  return du * du + dv * dv;
}

Floor::Floor(const Library& lib, const Layout& layout, ConnectCache& cache)
    : lib_(&lib), layout_(&layout), cache_(&cache), size_(layout.cell_size), masks_(cell_masks(layout)) {
  for (const Cell& cell : layout.cells)
    if (cell.type != CellType::Empty) {
      size_ = lib.patches[static_cast<size_t>(cell.patch)].size_x;
      break;
    }
}

bool Floor::present(int c) const { return c >= 0 && layout_->cells[static_cast<size_t>(c)].type != CellType::Empty; }

int Floor::cell_at(double X, double Y) const {
  const int i = static_cast<int>(std::floor((X - layout_->origin_x) / size_));
  const int j = static_cast<int>(std::floor((Y - layout_->origin_y) / size_));
  return layout_->inside(i, j) ? layout_->index(i, j) : -1;
}

const Patch& Floor::tile(int c) const {
  return lib_->patches[static_cast<size_t>(layout_->cells[static_cast<size_t>(c)].patch)];
}

const TileIndex& Floor::index(int c) {
  const int patch = layout_->cells[static_cast<size_t>(c)].patch;
  auto it = indexes_.find(patch);
  if (it == indexes_.end()) it = indexes_.emplace(patch, cache_->tile_index(tile(c))).first;
  return *it->second;
}

ReachClasses& Floor::reach_classes(int c, const std::shared_ptr<const JointsAtHeights>& heights) {
  const int patch = layout_->cells[static_cast<size_t>(c)].patch;
  auto it = reach_.find(patch);
  if (it == reach_.end()) {
    index(c);
    it = reach_.emplace(patch, cache_->reach_classes(indexes_.at(patch), heights)).first;
  }
  return *it->second;
}

const std::vector<char>& Floor::usable(int c) {
  const int patch = layout_->cells[static_cast<size_t>(c)].patch;
  const auto key = std::make_pair(patch, masks_[static_cast<size_t>(c)]);
  auto it = usable_.find(key);
  if (it == usable_.end()) it = usable_.emplace(key, usable_connections(tile(c), key.second)).first;
  return it->second;
}

void Floor::cells_near(double lx, double ly, double hx, double hy, double g, int& i0, int& i1, int& j0,
                       int& j1) const {
  const Layout& l = *layout_;
  i0 = std::max(0, static_cast<int>(std::floor((lx - g - l.origin_x) / size_)));
  i1 = std::min(l.width - 1, static_cast<int>(std::floor((hx + g - l.origin_x) / size_)));
  j0 = std::max(0, static_cast<int>(std::floor((ly - g - l.origin_y) / size_)));
  j1 = std::min(l.height - 1, static_cast<int>(std::floor((hy + g - l.origin_y) / size_)));
}

PlacedProp place_in_world(const Floor& floor, const std::vector<PlacedPart>& parts, bool row, const std::string& who) {
  const Library& lib = floor.lib();
  PlacedProp out;
  const int last = static_cast<int>(parts.size()) - 1;
  for (int pi = 0; pi <= last; ++pi) {
    const PlacedPart& part = parts[static_cast<size_t>(pi)];
    const Patch& p = lib.patches[static_cast<size_t>(part.patch)];
    Frame2 f{part.x, part.y, std::cos(part.yaw), std::sin(part.yaw), part.yaw};
    double cx, cy;
    f.to_world(0.5 * p.size_x, 0.5 * p.size_y, cx, cy);
    require(floor.present(floor.cell_at(cx, cy)),
            who + ": " + (last > 0 ? "part " + std::to_string(pi) + " ('" + p.name + "') " : std::string()) +
                "centred at (" + std::to_string(cx) + ", " + std::to_string(cy) +
                ") is off the floor (no tile there in the layout)");
    for (const Patch::Solid& b : solid_boxes(p)) {
      out.solids.push_back({f, b.min_x, b.min_y, b.max_x, b.max_y});
      out.boxes.push_back({f.x, f.y, f.c, f.s, b});
    }
    // Outer faces: all of a single prop; the row's joins (face 1 of a part
    // followed by another, face 3 of a part preceded by one) are inner.
    auto outer = [&](const Portal& q) {
      if (!row) return true;
      const int face = q.side == Side::Face ? q.face : static_cast<int>(q.side);
      if (face == 1 && pi < last) return false;
      if (face == 3 && pi > 0) return false;
      return true;
    };
    auto add = [&](const std::vector<Portal>& list, std::vector<WorldPortal>& to) {
      for (size_t i = 0; i < list.size(); ++i) {
        const Portal& q = list[i];
        if (!outer(q)) continue;
        WorldPortal w;
        w.part = pi;
        w.index = static_cast<int>(i);
        f.to_world(q.x, q.y, w.x, w.y);
        w.heading = wrap_angle(q.heading + part.yaw);
        w.pose_frame = q.pose_frame;
        to.push_back(w);
      }
    };
    add(p.entries, out.entries);
    add(p.exits, out.exits);
  }
  return out;
}

}  // namespace mp::props
