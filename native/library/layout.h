#pragma once
// The environment a crowd walks on: a rectangular grid of square cells, each
// holding one tile of the library and a cell type. Ground frame = Blender
// axes (Z up, metres); cell (i, j) covers
//   [x0 + i * size, x0 + (i + 1) * size] x [y0 + j * size, y0 + (j + 1) * size]
// with i the column along +X and j the row along +Y. Cells are stored row by
// row: index = j * width + i. See docs/runtime.md for the JSON and image forms.
#include <cstdint>
#include <string>
#include <vector>

#include "library/patch.h"
#include "library/prop_links.h"

namespace mp {

enum class CellType : std::uint8_t {
  Empty = 0,      // outside the world: no tile, never entered
  Walkable = 1,   // characters plan through it
  Forbidden = 2,  // a tile is there ("keep off the grass"): never planned
                  // through; characters standing on it leave as soon as they can
};

const char* cell_type_name(CellType t);
// "walkable" / "forbidden" / "empty"; throws mp::Error naming `what` otherwise.
CellType parse_cell_type(const std::string& name, const std::string& what);

struct Cell {
  CellType type = CellType::Empty;
  std::int32_t patch = -1;  // index into Library::patches (a Tile); -1 = the layout default
};

struct Layout {
  double origin_x = 0, origin_y = 0;  // minimum corner of cell (0, 0) [m]
  double cell_size = 0;               // [m]; 0 = the tiles' size
  int width = 0, height = 0;          // cells along X and along Y
  std::vector<Cell> cells;            // width * height, row by row
  // Props on the floor (seats, boxes, rows of obstacles), joined to the tiles
  // by World (prop_links.h). Names are unique and non-empty.
  std::vector<PropInstance> props;

  int index(int i, int j) const { return j * width + i; }
  bool inside(int i, int j) const { return i >= 0 && j >= 0 && i < width && j < height; }
  const Cell& at(int i, int j) const { return cells[static_cast<size_t>(index(i, j))]; }
  Cell& at(int i, int j) { return cells[static_cast<size_t>(index(i, j))]; }

  // The neighbour of cell c across side s (South, East, North, West), or -1.
  int neighbour(int c, Side s) const;

  // Throws mp::Error when the grid is inconsistent: sizes, cell count, a
  // patch index that is not a tile of `lib`, tiles of different sizes, a cell
  // size that is not the tile size, no walkable cell, a bad prop (see
  // validate_prop), two props with the same name, or a grid or state count
  // above the limits (check_grid_size, check_state_count).
  void validate(const Library& lib) const;

};

// Throws mp::Error when a width x height grid has more cells than
// limits::kMaxLayoutCells (common/limits.h), before anything is allocated.
void check_grid_size(std::int64_t width, std::int64_t height);
// Throws mp::Error when the planning states a World would build for
// `layout` (cells x tile entries + prop parts x portals, counted in 64 bits)
// pass limits::kMaxWorldStates: the runtime's state ids are 32-bit. Cells
// and props with bad patch indices are skipped (validate reports them).
void check_state_count(const Library& lib, const Layout& layout);

// Throws mp::Error naming the prop when it cannot be placed: patch index not
// a Prop patch or a row's lower end (lower end, middle, upper end
// consecutive in the library), non-finite x / y / yaw, periods outside
// [0, 1000] (and not 0 for a Prop patch), capacity < 0, use_probability
// outside [0, 1], empty name.
void validate_prop(const Library& lib, const PropInstance& prop);

// The one row rule: patch p is a row's lower end when the lower end, a
// middle and the upper end follow each other in the library from p.
bool is_row_lower_end(const Library& lib, int p);
// Patches a layout prop may name: Prop patches and rows' lower ends, ascending.
std::vector<int> prop_patch_indices(const Library& lib);

// Parts a prop has: 1 for a Prop patch, periods + 2 for a row.
int prop_part_count(const Library& lib, const PropInstance& prop);
// Patch index of part p (row: lower end, middle x periods, upper end).
int prop_part_patch(const Library& lib, const PropInstance& prop, int part);

}  // namespace mp
