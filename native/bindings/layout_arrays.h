#pragma once
// A layout grid given as NumPy arrays, as the crowd and props bindings take
// it from python/motionpatch/crowd_layout.py: cell types height x width
// (0 empty, 1 walkable, 2 forbidden), tile patch indices of the same shape
// (-1 = the layout default), and the origin of cell (0, 0) [m].
#include <pybind11/numpy.h>

#include <cstdint>
#include <string>

#include "common/error.h"
#include "library/layout.h"

namespace mp::bindings {

inline Layout layout_from_arrays(pybind11::array_t<std::uint8_t, pybind11::array::c_style | pybind11::array::forcecast> types,
                                 pybind11::array_t<std::int32_t, pybind11::array::c_style | pybind11::array::forcecast> patches,
                                 double x0, double y0) {
  if (types.ndim() != 2) throw Error("layout: cell types must be a 2-D array (height x width)");
  if (patches.ndim() != 2 || patches.shape(0) != types.shape(0) || patches.shape(1) != types.shape(1))
    throw Error("layout: tile indices must have the shape of the cell types");
  check_grid_size(types.shape(1), types.shape(0));  // before the int casts and the allocation
  Layout l;
  l.height = static_cast<int>(types.shape(0));
  l.width = static_cast<int>(types.shape(1));
  l.origin_x = x0;
  l.origin_y = y0;
  l.cells.resize(static_cast<size_t>(l.width) * static_cast<size_t>(l.height));
  for (size_t c = 0; c < l.cells.size(); ++c) {
    const std::uint8_t t = types.data()[c];
    if (t > 2) throw Error("layout: cell type " + std::to_string(t) + " (0 empty, 1 walkable, 2 forbidden)");
    l.cells[c].type = static_cast<CellType>(t);
    l.cells[c].patch = patches.data()[c];
  }
  return l;
}

}  // namespace mp::bindings
