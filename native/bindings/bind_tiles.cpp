// The tiles room: motionpatch._core.build_tile(...), build_transition(...),
// check_tile, random_walk, and helpers the tests compare with NumPy/networkx.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "bindings/params.h"
#include "bindings/py_progress.h"
#include "bindings/registry.h"
#include "common/error.h"
#include "library/tile_words.h"
#include "tiles/build_tile.h"
#include "tiles/ground_path.h"
#include "tiles/library_motion.h"
#include "tiles/pruning.h"
#include "tiles/strong_components.h"
#include "tiles/tile_check.h"
#include "tiles/transition_tile.h"

namespace py = pybind11;

namespace {

const mp::Patch& tile_of(const mp::Library& lib, int patch) {
  if (patch < 0 || patch >= static_cast<int>(lib.patches.size())) throw mp::Error("patch index out of range");
  return lib.patches[static_cast<size_t>(patch)];
}

py::array_t<double> to_array(const std::vector<double>& v) {
  return py::array_t<double>(static_cast<py::ssize_t>(v.size()), v.data());
}

// TileBuildOptions from keywords: TileParams' fields by their names, the
// similarity ones prefixed where a bare name would be unclear; `threads`
// serves both the connection search and the similarity search.
const mp::bindings::Params<mp::TileBuildOptions>& tile_build_params() {
  using O = mp::TileBuildOptions;
  using T = mp::TileParams;
  using P = mp::bindings::Params<O>;
  static const P p = [] {
    P q("tile parameters");
    q.field("size", &O::tile, &T::size).field("name", &O::tile, &T::name)
        .field("motion_type", &O::tile, &T::motion_type).field("fps", &O::tile, &T::fps)
        .field("grid_offsets", &O::tile, &T::grid_offsets).field("symmetry", &O::tile, &T::symmetry)
        .field("corner_margin", &O::tile, &T::corner_margin)
        .field("max_position_edit", &O::tile, &T::max_position_edit)
        .field("position_edit_per_metre", &O::tile, &T::position_edit_per_metre)
        .field("max_heading_edit", &O::tile, &T::max_heading_edit)
        .field("heading_edit_per_metre", &O::tile, &T::heading_edit_per_metre)
        .field("min_length", &O::tile, &T::min_length).field("max_duration", &O::tile, &T::max_duration)
        .field("inside_tolerance", &O::tile, &T::inside_tolerance).field("max_jumps", &O::tile, &T::max_jumps)
        .field("jump_window", &O::tile, &T::jump_window).field("jump_fanout", &O::tile, &T::jump_fanout)
        .field("max_starts", &O::tile, &T::max_starts)
        .field("local_minima_only", &O::tile, &T::local_minima_only)
        .field("max_connections_per_side", &O::tile, &T::max_connections_per_side)
        .field("require_omni", &O::tile, &T::require_omni)
        .field("keep_largest_scc", &O::tile, &T::keep_largest_scc)
        .field("family", &O::tile, &T::family)
        .field("similarity_threshold", &O::similarity, &mp::SimilarityParams::threshold)
        .field("velocity_weight", &O::similarity, &mp::SimilarityParams::velocity_weight)
        .field("root_velocity_weight", &O::similarity, &mp::SimilarityParams::root_velocity_weight)
        .field("top_k", &O::similarity, &mp::SimilarityParams::top_k)
        .custom("threads", [](O& o, py::handle v, const std::string& what) {
          o.tile.threads = o.similarity.threads = P::value<int>(v, what, "threads");
        });
    return q;
  }();
  return p;
}

void bind_tile_building(py::module_& m) {
  m.def("build_tile",
        [](const mp::Database& db, const mp::SimilarityIndex* similar, py::object progress, const py::kwargs& kw) {
          const mp::TileBuildOptions o = tile_build_params().read(kw);
          mp::py::PyProgress prog(progress);
          py::gil_scoped_release release;
          if (similar) return mp::build_tile_with_similarity(db, *similar, o, &prog);
          return mp::build_tile(db, o, &prog);
        },
        py::arg("db"), py::arg("similarity") = nullptr, py::arg("progress") = py::none(),
        "Build one square tile from `db` (metres). Keywords: the fields of TileParams (native/tiles/tile_params.h: "
        "size, name, motion_type, fps, grid_offsets, symmetry, corner_margin, max_position_edit, "
        "position_edit_per_metre, max_heading_edit, heading_edit_per_metre, min_length, max_duration, "
        "inside_tolerance, max_jumps, jump_window, jump_fanout, max_starts, local_minima_only, "
        "max_connections_per_side, require_omni, family, keep_largest_scc, threads) and similarity_threshold, "
        "velocity_weight, root_velocity_weight, top_k; unset ones keep the C++ defaults.");

  m.def("similarity_from_csr", [](std::vector<std::int64_t> offsets, std::vector<std::int32_t> neighbours,
                                  std::vector<float> distances, double threshold) {
    mp::require(!offsets.empty() && offsets.front() == 0 && offsets.back() == static_cast<std::int64_t>(neighbours.size()),
                "similarity_from_csr: offsets must start at 0 and end at len(neighbours)");
    mp::require(distances.empty() || distances.size() == neighbours.size(),
                "similarity_from_csr: distances must be empty or as long as neighbours");
    const int frames = static_cast<int>(offsets.size()) - 1;
    for (size_t f = 0; f + 1 < offsets.size(); ++f) {
      mp::require(offsets[f] <= offsets[f + 1], "similarity_from_csr: offsets must not decrease");
      for (std::int64_t i = offsets[f]; i < offsets[f + 1]; ++i)
        mp::require(neighbours[i] >= 0 && neighbours[i] < frames && (i == offsets[f] || neighbours[i - 1] < neighbours[i]),
                    "similarity_from_csr: neighbour lists must be sorted frame indices in range");
    }
    mp::SimilarityIndex s;
    s.offsets = std::move(offsets);
    s.neighbours = std::move(neighbours);
    s.distances = distances.empty() ? std::vector<float>(s.neighbours.size(), 0.0f) : std::move(distances);
    s.params.threshold = threshold;
    return s;
  }, py::arg("offsets"), py::arg("neighbours"), py::arg("distances") = std::vector<float>{},
     py::arg("threshold") = 0.0,
     "A SimilarityIndex from CSR arrays (a cached index, or a synthetic one in tests), checked.");
}

// A built tile's checks, and the builder's graph steps on bare graphs (for
// the tests' networkx oracle).
void bind_tile_checks(py::module_& m) {
  m.def("check_tile", [](const mp::Library& lib, int patch, double tolerance) {
    const mp::TileCheck c = mp::check_tile(tile_of(lib, patch), tolerance);
    py::dict r;
    r["ok"] = c.ok();
    r["entries"] = c.entries;
    r["exits"] = c.exits;
    r["connections"] = c.connections;
    r["entries_missing_a_side"] = c.entries_missing_a_side;
    r["exits_without_partner"] = c.exits_without_partner;
    r["partner_mismatches"] = c.partner_mismatches;
    r["components"] = c.components;
    r["expected_components"] = c.expected_components;
    r["lanes"] = c.lanes;
    r["turns"] = c.turns;
    r["samples_off_entry"] = c.samples_off_entry;
    r["samples_off_exit"] = c.samples_off_exit;
    r["samples_outside"] = c.samples_outside;
    r["max_entry_gap"] = c.max_entry_gap;
    r["max_exit_gap"] = c.max_exit_gap;
    r["complete_masks"] = c.complete_masks;
    return r;
  }, py::arg("library"), py::arg("patch") = 0, py::arg("tolerance") = 0.1);

  m.def("random_walk", [](const mp::Library& lib, long long transitions, int patch, unsigned long long seed, int mask) {
    mp::RandomWalk w;
    {
      py::gil_scoped_release release;
      w = mp::random_walk(tile_of(lib, patch), transitions, seed, mask);
    }
    py::dict r;
    r["transitions"] = w.transitions;
    r["dead_ends"] = w.dead_ends;
    r["frames"] = w.frames;
    r["jumps"] = w.jumps;
    r["distinct_tiles"] = w.distinct_tiles;
    r["max_distance"] = w.max_distance;
    return r;
  }, py::arg("library"), py::arg("transitions"), py::arg("patch") = 0, py::arg("seed") = 1, py::arg("mask") = 15);

  m.def("strong_components", [](std::vector<std::int64_t> offsets, std::vector<int> targets) {
    int count = 0;
    auto comp = mp::strong_components(offsets, targets, &count);
    return py::make_tuple(py::array_t<int>(static_cast<py::ssize_t>(comp.size()), comp.data()), count);
  }, py::arg("offsets"), py::arg("targets"), "Tarjan's SCC over a CSR graph: (component per node, count).");

  m.def("prune_for_completeness", [](int pairs, std::vector<int> exit_side, std::vector<int> conn_entry,
                                     std::vector<int> conn_exit, bool require_omni, bool keep_largest_scc,
                                     bool lanes) {
    mp::PruneInput in;
    in.pairs = pairs;
    mp::require(static_cast<int>(exit_side.size()) == pairs && conn_entry.size() == conn_exit.size(),
                "prune_for_completeness: inconsistent sizes");
    for (int s : exit_side) {
      mp::require(s >= 0 && s < 4, "prune_for_completeness: side must be 0..3");
      in.exit_side.push_back(static_cast<mp::Side>(s));
    }
    for (size_t i = 0; i < conn_entry.size(); ++i)
      mp::require(conn_entry[i] >= 0 && conn_entry[i] < pairs && conn_exit[i] >= 0 && conn_exit[i] < pairs,
                  "prune_for_completeness: connection end out of range");
    in.conn_entry = std::move(conn_entry);
    in.conn_exit = std::move(conn_exit);
    in.require_omni = require_omni;
    in.keep_largest_scc = keep_largest_scc;
    if (lanes) mp::use_lane_rule(in);
    const mp::PruneResult r = mp::prune_for_completeness(in);
    py::dict out;
    out["pair_alive"] = py::array_t<bool>(static_cast<py::ssize_t>(r.pair_alive.size()),
                                          reinterpret_cast<const bool*>(r.pair_alive.data()));
    out["connection_alive"] = py::array_t<bool>(static_cast<py::ssize_t>(r.connection_alive.size()),
                                                reinterpret_cast<const bool*>(r.connection_alive.data()));
    out["removed_by_omni"] = r.removed_by_omni;
    out["removed_by_scc"] = r.removed_by_scc;
    out["rounds"] = r.rounds;
    return out;
  }, py::arg("pairs"), py::arg("exit_side"), py::arg("conn_entry"), py::arg("conn_exit"),
     py::arg("require_omni") = true, py::arg("keep_largest_scc") = true, py::arg("lanes") = false,
     "The builder's pruning on a bare graph (exit i's partner is entry i); lanes: the lane rule "
     "(straight on and back, one component per axis).");
}

// The ground path and fold error of a database, and tile kinds in words.
void bind_tile_words(py::module_& m) {
  m.def("ground_path", [](const mp::Database& db) {
    mp::GroundPath g;
    {
      py::gil_scoped_release release;
      g = mp::ground_path(db);
    }
    py::dict r;
    r["x"] = to_array(g.x);
    r["y"] = to_array(g.y);
    r["yaw"] = to_array(g.yaw);
    r["height"] = to_array(g.height);
    r["forward_axis"] = py::make_tuple(g.forward_axis.x(), g.forward_axis.y(), g.forward_axis.z());
    return r;
  }, py::arg("db"), "Pelvis ground path (Blender axes): x, y, yaw (unwrapped per take), height; db in metres.");

  m.def("fold_error", [](const mp::Database& db) {
    py::gil_scoped_release release;
    return mp::fold_error(db);
  }, py::arg("db"), "Largest joint position error [m] from folding per-frame translations into the root.");

  m.def("tile_kind_words", [](int mask) { return mp::kind_words(mask); }, py::arg("mask"),
        "The tile kind of a cell with these open sides (bit s = side s, S E N W), in words.");
  m.def("sides_words", [](int mask) { return mp::sides_words(mask); }, py::arg("mask"),
        "Open sides (bit s = side s, S E N W) in words: 'the south and north sides'.");
  m.def("missing_ways", [](const mp::Library& lib, int patch, int mask) {
    return mp::missing_ways(tile_of(lib, patch), mask);
  }, py::arg("library"), py::arg("patch"), py::arg("mask"),
     "Why the tile cannot serve a cell with open sides `mask`, in words ('' when it can).");
}

// TransitionParams from keywords, by their field names.
const mp::bindings::Params<mp::TransitionParams>& transition_params() {
  using T = mp::TransitionParams;
  using P = mp::bindings::Params<T>;
  static const P p = [] {
    P q("transition parameters");
    q.field("blend_seconds", &T::blend_seconds).field("max_position_edit", &T::max_position_edit)
        .field("max_heading_edit", &T::max_heading_edit).field("inside_tolerance", &T::inside_tolerance)
        .field("switch_begin", &T::switch_begin).field("switch_end", &T::switch_end)
        .field("phase_window", &T::phase_window).field("max_connections_per_entry", &T::max_connections_per_entry);
    return q;
  }();
  return p;
}

// Transition tiles between two tile types (tiles/transition_tile.h).
void bind_transitions(py::module_& m) {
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
        "max_position_edit, max_heading_edit, inside_tolerance, switch_begin, switch_end, phase_window, "
        "max_connections_per_entry).");
}

}  // namespace

MP_BINDINGS(tiles) {
  bind_tile_building(m);
  bind_tile_checks(m);
  bind_tile_words(m);
  bind_transitions(m);
}
