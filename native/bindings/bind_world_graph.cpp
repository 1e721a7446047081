// The runtime's own move graph of a floor layout (no props), for tests and
// tools that check it with independent code (networkx): every tile state and
// every move World::for_each_move offers, as NumPy arrays.
#include <pybind11/numpy.h>

#include <cstdint>
#include <vector>

#include "bindings/layout_arrays.h"
#include "bindings/registry.h"
#include "runtime/world.h"

namespace py = pybind11;

namespace {

template <class T>
py::array_t<T> to_array(const std::vector<T>& v) {
  py::array_t<T> a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

py::dict move_graph(const mp::World& w) {
  const int states = w.tile_state_count();
  std::vector<std::int32_t> cell(static_cast<size_t>(states)), entry(static_cast<size_t>(states));
  std::vector<std::uint8_t> safe(static_cast<size_t>(states)), live(static_cast<size_t>(states));
  std::vector<std::int32_t> from, to, patch, conn;
  for (int s = 0; s < states; ++s) {
    const int c = w.state_cell(s);
    cell[static_cast<size_t>(s)] = c;
    entry[static_cast<size_t>(s)] = s - w.state(c, 0);
    safe[static_cast<size_t>(s)] = w.safe(s) ? 1 : 0;
    live[static_cast<size_t>(s)] = w.live(c, s - w.state(c, 0)) ? 1 : 0;
    w.for_each_move(s, [&](const mp::Move& m, int dest) {
      from.push_back(s);
      to.push_back(dest);
      patch.push_back(m.patch);
      conn.push_back(m.conn);
    });
  }
  py::dict d;
  d["cell"] = to_array(cell);
  d["entry"] = to_array(entry);
  d["safe"] = to_array(safe);
  d["live"] = to_array(live);
  d["from"] = to_array(from);
  d["to"] = to_array(to);
  d["patch"] = to_array(patch);
  d["conn"] = to_array(conn);
  return d;
}

}  // namespace

MP_BINDINGS_ORDERED(world_graph, 63) {
  m.def("layout_moves", [](const mp::Library& lib, py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast> types,
                           py::array_t<std::int32_t, py::array::c_style | py::array::forcecast> patches, double x0,
                           double y0) {
    mp::Layout layout = mp::bindings::layout_from_arrays(types, patches, x0, y0);
    py::dict out;
    {
      py::gil_scoped_release release;
      const mp::World world(lib, layout);
      py::gil_scoped_acquire acquire;
      out = move_graph(world);
    }
    return out;
  }, py::arg("library"), py::arg("types"), py::arg("patches"), py::arg("x0") = 0.0, py::arg("y0") = 0.0,
     "The World's move graph of a floor layout without props: per tile state its cell, entry, safe and live flags; "
     "per move (World::for_each_move, tile connections) from, to (-1 nowhere), patch and connection.");
}
