#include "library/layout.h"

#include <cmath>
#include <set>

#include "common/error.h"
#include "common/limits.h"

namespace mp {

const char* cell_type_name(CellType t) {
  switch (t) {
    case CellType::Empty: return "empty";
    case CellType::Walkable: return "walkable";
    case CellType::Forbidden: return "forbidden";
  }
  return "?";
}

CellType parse_cell_type(const std::string& name, const std::string& what) {
  if (name == "walkable") return CellType::Walkable;
  if (name == "forbidden") return CellType::Forbidden;
  if (name == "empty") return CellType::Empty;
  fail(what + ": cell type must be 'walkable', 'forbidden' or 'empty', not '" + name + "'");
}

int Layout::neighbour(int c, Side s) const {
  const int i = c % width, j = c / width;
  int ni = i, nj = j;
  switch (s) {
    case Side::South: --nj; break;
    case Side::East: ++ni; break;
    case Side::North: ++nj; break;
    case Side::West: --ni; break;
    default: return -1;
  }
  return inside(ni, nj) ? index(ni, nj) : -1;
}

void check_grid_size(std::int64_t width, std::int64_t height) {
  require(width > 0 && height > 0, "layout: width and height must be positive, got " + std::to_string(width) +
                                       " x " + std::to_string(height));
  // Each side is bounded first, so the product cannot overflow.
  if (width > limits::kMaxLayoutCells || height > limits::kMaxLayoutCells || width * height > limits::kMaxLayoutCells)
    fail("layout: " + std::to_string(width) + " x " + std::to_string(height) + " cells is more than the limit of " +
         std::to_string(limits::kMaxLayoutCells) + " cells; use a smaller grid (or larger tiles)");
}

void check_state_count(const Library& lib, const Layout& layout) {
  std::int64_t tile_states = 0, prop_states = 0;
  const auto patches = static_cast<std::int64_t>(lib.patches.size());
  for (const Cell& cell : layout.cells)
    if (cell.type != CellType::Empty && cell.patch >= 0 && cell.patch < patches)
      tile_states += static_cast<std::int64_t>(lib.patches[static_cast<size_t>(cell.patch)].entries.size());
  for (const PropInstance& prop : layout.props) {
    if (prop.patch < 0 || prop.patch >= patches || prop.periods < 0 || prop.periods > 1000) continue;  // validate_prop's job
    for (int part = 0; part < prop_part_count(lib, prop); ++part) {
      const int at = prop_part_patch(lib, prop, part);
      if (at >= patches) break;
      const Patch& p = lib.patches[static_cast<size_t>(at)];
      prop_states += static_cast<std::int64_t>(p.entries.size() + p.exits.size());
    }
  }
  const std::int64_t total = tile_states + prop_states;
  if (total > limits::kMaxWorldStates)
    fail("layout: " + std::to_string(layout.cells.size()) + " cells with " + std::to_string(tile_states) +
         " tile entries in all (cells x entries of their tiles) and " + std::to_string(prop_states) +
         " prop portals = " + std::to_string(total) + " planning states; the limit is " +
         std::to_string(limits::kMaxWorldStates) + ". Use a smaller grid or a library with fewer entries per tile");
}

void Layout::validate(const Library& lib) const {
  check_grid_size(width, height);
  check_state_count(lib, *this);  // first: a huge layout is refused before the per-cell checks
  require(cells.size() == static_cast<size_t>(width) * static_cast<size_t>(height),
          "layout: " + std::to_string(width) + " x " + std::to_string(height) + " grid needs " +
              std::to_string(width * height) + " cells, got " + std::to_string(cells.size()));
  require(std::isfinite(origin_x) && std::isfinite(origin_y) && std::abs(origin_x) <= limits::kMaxLayoutCoordinate &&
              std::abs(origin_y) <= limits::kMaxLayoutCoordinate,
          "layout: origin (" + std::to_string(origin_x) + ", " + std::to_string(origin_y) +
              ") m must be finite and within " + std::to_string(static_cast<int>(limits::kMaxLayoutCoordinate)) +
              " m of 0 (the crowd's float32 output loses centimetres beyond it)");
  double tile_size = -1;
  int walkable = 0;
  for (int c = 0; c < static_cast<int>(cells.size()); ++c) {
    const Cell& cell = cells[static_cast<size_t>(c)];
    // (named only on failure: a layout may have millions of cells)
    auto where = [&] { return "layout cell (" + std::to_string(c % width) + ", " + std::to_string(c / width) + ")"; };
    const int t = static_cast<int>(cell.type);
    if (t < 0 || t > 2) fail(where() + ": unknown cell type " + std::to_string(t));
    if (cell.type == CellType::Empty) continue;
    if (cell.type == CellType::Walkable) ++walkable;
    if (!(cell.patch >= 0 && cell.patch < static_cast<int>(lib.patches.size())))
      fail(where() + ": tile index " + std::to_string(cell.patch) + " is not in the library (it has " +
                std::to_string(lib.patches.size()) + " patches)");
    const Patch& p = lib.patches[static_cast<size_t>(cell.patch)];
    if (!is_floor_patch(p.kind)) fail(where() + ": patch '" + p.name + "' is not a floor tile (nor a transition tile)");
    if (!(p.size_x > 0 && std::abs(p.size_x - p.size_y) < 1e-4f))
      fail(where() + ": tile '" + p.name + "' is not square (" + std::to_string(p.size_x) + " x " +
                std::to_string(p.size_y) + " m)");
    if (tile_size < 0) tile_size = p.size_x;
    if (!(std::abs(tile_size - p.size_x) < 1e-4))
      fail(where() + ": tile '" + p.name + "' is " + std::to_string(p.size_x) + " m but other cells use " +
                std::to_string(tile_size) + " m tiles");
  }
  require(walkable > 0, "layout: no walkable cell");
  require(cell_size == 0 || std::abs(cell_size - tile_size) < 1e-4,
          "layout: cell size " + std::to_string(cell_size) + " m differs from the tile size " +
              std::to_string(tile_size) + " m");
  std::set<std::string> names;
  for (const PropInstance& prop : props) {
    validate_prop(lib, prop);
    require(names.insert(prop.name).second, "layout: two props are named '" + prop.name + "'");
  }
}

bool is_row_lower_end(const Library& lib, int p) {
  const auto n = static_cast<int>(lib.patches.size());
  return p >= 0 && p + 2 < n && lib.patches[static_cast<size_t>(p)].kind == PatchKind::ExtensibleEnd &&
         lib.patches[static_cast<size_t>(p) + 1].kind == PatchKind::ExtensibleMiddle &&
         lib.patches[static_cast<size_t>(p) + 2].kind == PatchKind::ExtensibleEnd;
}

std::vector<int> prop_patch_indices(const Library& lib) {
  std::vector<int> out;
  for (int p = 0; p < static_cast<int>(lib.patches.size()); ++p)
    if (lib.patches[static_cast<size_t>(p)].kind == PatchKind::Prop || is_row_lower_end(lib, p)) out.push_back(p);
  return out;
}

void validate_prop(const Library& lib, const PropInstance& prop) {
  require(!prop.name.empty(), "layout prop: every prop needs a name");
  const std::string where = "layout prop '" + prop.name + "'";
  const int n = static_cast<int>(lib.patches.size());
  require(prop.patch >= 0 && prop.patch < n, where + ": patch index " + std::to_string(prop.patch) +
                                                 " is not in the library (it has " + std::to_string(n) + " patches)");
  const Patch& p = lib.patches[static_cast<size_t>(prop.patch)];
  const bool row = is_row_lower_end(lib, prop.patch);
  require(p.kind == PatchKind::Prop || row,
          where + ": patch '" + p.name + "' is not a prop patch (a seat, box or obstacle patch, or the lower end of a "
                  "row: lower end, middle, upper end consecutive in the library)");
  require(std::isfinite(prop.x) && std::isfinite(prop.y) && std::isfinite(prop.yaw),
          where + ": x, y and yaw must be finite numbers");
  require(prop.periods >= 0 && prop.periods <= 1000,
          where + ": periods must be in [0, 1000], got " + std::to_string(prop.periods));
  require(row || prop.periods == 0, where + ": periods is for rows; patch '" + p.name + "' is a single prop, use 0");
  require(prop.capacity >= 0, where + ": capacity must be >= 0 (0 = unlimited), got " + std::to_string(prop.capacity));
  require(prop.use_probability >= 0 && prop.use_probability <= 1,
          where + ": use_probability must be in [0, 1], got " + std::to_string(prop.use_probability));
}

int prop_part_count(const Library& lib, const PropInstance& prop) {
  return lib.patches[static_cast<size_t>(prop.patch)].kind == PatchKind::Prop ? 1 : prop.periods + 2;
}

int prop_part_patch(const Library& lib, const PropInstance& prop, int part) {
  if (lib.patches[static_cast<size_t>(prop.patch)].kind == PatchKind::Prop) return prop.patch;
  if (part == 0) return prop.patch;
  return part == prop.periods + 1 ? prop.patch + 2 : prop.patch + 1;
}

}  // namespace mp
