// Turns inside a segment (runtime/segment_turns.h) for tests and tools: a
// library tile's turn table and its transition distance, the frame distance
// both it and the similarity search use (motion/frame_distance.h) over given
// features, and where each character of a crowd is committed to go.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "bindings/registry.h"
#include "common/error.h"
#include "motion/frame_distance.h"
#include "runtime/crowd.h"
#include "runtime/segment_turns.h"

namespace py = pybind11;

namespace {

template <class T>
py::array_t<T> to_array(const std::vector<T>& v) {
  py::array_t<T> a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

// The turns at every turn point of the listed connections of `patch` on
// the tile sides in `sides` (a mask of 1 << side), as parallel arrays (in
// the order listed, then by turn point); `reference`: by the test-only
// reference search (SegmentTurns::at_reference). `first_sides`: each point
// is asked for those sides first (the search keeps them and searches only
// the rest when asked for `sides`).
py::dict turn_table(mp::SegmentTurns& t, const mp::Library& lib, int patch, const std::vector<int>& conns,
                    bool reference, int sides, int first_sides) {
  std::vector<std::int32_t> from, at, to, to_sample;
  std::vector<float> dist;
  const mp::Patch& p = lib.patches[static_cast<size_t>(patch)];
  for (int c : conns) {
    if (c < 0 || static_cast<size_t>(c) >= p.connections.size())
      throw mp::Error("segment_turn_table: connection " + std::to_string(c) + " is not in patch '" + p.name + "'");
    for (int i = 0; i < p.connections[static_cast<size_t>(c)].sample_count; ++i) {
      if (first_sides && !reference) t.at(patch, c, i, first_sides);
      for (const mp::SegmentTurn& x : reference ? t.at_reference(patch, c, i, sides) : t.at(patch, c, i, sides)) {
        from.push_back(c);
        at.push_back(x.at);
        to.push_back(x.to_conn);
        to_sample.push_back(x.to_sample);
        dist.push_back(x.distance);
      }
    }
  }
  py::dict d;
  d["from_conn"] = to_array(from);
  d["at"] = to_array(at);
  d["to_conn"] = to_array(to);
  d["to_sample"] = to_array(to_sample);
  d["distance"] = to_array(dist);
  return d;
}

using Doubles = py::array_t<double, py::array::c_style | py::array::forcecast>;

// D(a, b) of motion/frame_distance.h from two frames' features (rotations K x 4 wxyz, angular
// velocities K x 3 [rad/s], pelvis velocity 3 [m/s]) and K weights.
double features_distance(const Doubles& qa, const Doubles& qb, const Doubles& wa, const Doubles& wb, const Doubles& va,
                         const Doubles& vb, const std::vector<double>& weights, double nu, double mu) {
  const py::ssize_t K = static_cast<py::ssize_t>(weights.size());
  auto check = [](const Doubles& a, py::ssize_t want, const char* name) {
    if (a.size() != want)
      throw mp::Error(std::string("frame_features_distance: ") + name + " has " + std::to_string(a.size()) +
                      " values, expected " + std::to_string(want));
  };
  check(qa, 4 * K, "rotations_a");
  check(qb, 4 * K, "rotations_b");
  check(wa, 3 * K, "angular_velocities_a");
  check(wb, 3 * K, "angular_velocities_b");
  check(va, 3, "root_velocity_a");
  check(vb, 3, "root_velocity_b");
  const mp::FrameFeatures<double> a{qa.data(), wa.data(), va.data()}, b{qb.data(), wb.data(), vb.data()};
  return std::sqrt(mp::frame_distance2(a, b, weights.data(), static_cast<int>(K), nu, mu, INFINITY));
}

}  // namespace

MP_BINDINGS_ORDERED(segment_turns, 64) {
  py::class_<mp::SegmentTurnParams>(m, "SegmentTurnParams", "Where turns inside a segment may be (segment_turns.h).")
      .def(py::init<>())
      .def_readwrite("position_tolerance", &mp::SegmentTurnParams::position_tolerance)
      .def_readwrite("heading_tolerance", &mp::SegmentTurnParams::heading_tolerance)
      .def_readwrite("threshold", &mp::SegmentTurnParams::threshold)
      .def_readwrite("stride", &mp::SegmentTurnParams::stride)
      .def_readwrite("min_tail", &mp::SegmentTurnParams::min_tail)
      .def_readwrite("velocity_weight", &mp::SegmentTurnParams::velocity_weight)
      .def_readwrite("root_velocity_weight", &mp::SegmentTurnParams::root_velocity_weight);
  m.def("segment_turn_table", [](const mp::Library& lib, int patch, const std::vector<int>& conns,
                                 const mp::SegmentTurnParams& params, bool reference, int sides, int first_sides) {
    mp::SegmentTurns t(lib, {patch}, params);
    return turn_table(t, lib, patch, conns, reference, sides, first_sides);
  }, py::arg("library"), py::arg("patch"), py::arg("connections"), py::arg("params") = mp::SegmentTurnParams{},
        py::arg("reference") = false, py::arg("sides") = mp::kAllTurnSides, py::arg("first_sides") = 0,
        "Turns inside the listed connections of floor patch `patch` leaving through the tile sides in `sides` "
        "(mask of 1 << side, default all): dict of arrays from_conn, at, to_conn, to_sample, distance. "
        "reference=True: by the search without per-frame terms, all sides at once (test reference). first_sides: "
        "each point is first asked for those sides only (the search keeps them, then searches the rest).");
  m.def("segment_turn_distance", [](const mp::Library& lib, int patch, int a, int i, int b, int j,
                                    const mp::SegmentTurnParams& params) {
    return mp::SegmentTurns(lib, {}, params).distance(patch, a, i, b, j);
  }, py::arg("library"), py::arg("patch"), py::arg("a"), py::arg("i"), py::arg("b"), py::arg("j"),
        py::arg("params") = mp::SegmentTurnParams{},
        "Transition distance from sample i of connection a to sample j of connection b [weighted rad].");
  m.def("frame_features_distance", &features_distance, py::arg("rotations_a"), py::arg("rotations_b"),
        py::arg("angular_velocities_a"), py::arg("angular_velocities_b"), py::arg("root_velocity_a"),
        py::arg("root_velocity_b"), py::arg("weights"), py::arg("velocity_weight") = mp::kDefaultVelocityWeight,
        py::arg("root_velocity_weight") = mp::kDefaultRootVelocityWeight,
        "The frame distance shared by the similarity search and the turns inside a segment "
        "(motion/frame_distance.h) between two frames' features [weighted rad].");
  auto crowd = py::reinterpret_borrow<py::class_<mp::Crowd>>(m.attr("CrowdCore"));
  crowd.def("character_destination_cells", [](const mp::Crowd& c) {
    // per character: the cell its committed segment leads into (-1: a prop state or nowhere)
    py::array_t<std::int32_t> a(c.characters());
    for (int k = 0; k < c.characters(); ++k) {
      const mp::World& w = c.world_of(k);
      const int s = w.destination(c.character_move(k));
      a.mutable_data()[k] = s >= 0 && !w.is_prop_state(s) ? w.state_cell(s) : -1;
    }
    return a;
  });
  crowd.def("segment_turn_points", [](const mp::Crowd& c) {
    return c.segment_turns() ? c.segment_turns()->points_searched() : 0;
  }, "Turn points searched so far (0 while segment_turns is off).");
}
