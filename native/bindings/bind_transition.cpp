// Transition tiles: motionpatch._core.build_transition(...) (tiles/transition_tile.h).
#include <pybind11/stl.h>

#include "bindings/params.h"
#include "bindings/registry.h"
#include "tiles/transition_tile.h"

namespace py = pybind11;

namespace {

// TransitionParams from keywords, by their field names.
const mp::bindings::Params<mp::TransitionParams>& transition_params() {
  using T = mp::TransitionParams;
  using P = mp::bindings::Params<T>;
  static const P p = [] {
    P q("transition parameters");
    q.field("blend_seconds", &T::blend_seconds).field("max_position_edit", &T::max_position_edit)
        .field("max_heading_edit", &T::max_heading_edit).field("inside_tolerance", &T::inside_tolerance)
        .field("switch_begin", &T::switch_begin).field("switch_end", &T::switch_end)
        .field("max_connections_per_entry", &T::max_connections_per_entry);
    return q;
  }();
  return p;
}

}  // namespace

MP_BINDINGS(transition) {
  m.def("build_transition",
        [](const mp::Library& lib, const std::string& a, const std::string& b, const py::kwargs& kw) {
          const mp::TransitionParams p = transition_params().read(kw);
          py::gil_scoped_release release;
          const mp::TransitionBuild t = mp::build_transition(lib, a, b, p);
          return std::make_pair(mp::with_transitions(lib, t), t.report);
        },
        py::arg("library"), py::arg("a"), py::arg("b"),
        "The library with the four transition tiles between tiles `a` and `b` added (or replaced), and the JSON "
        "report. Keywords: the fields of TransitionParams (native/tiles/transition_tile.h: blend_seconds, "
        "max_position_edit, max_heading_edit, inside_tolerance, switch_begin, switch_end, "
        "max_connections_per_entry).");
}
