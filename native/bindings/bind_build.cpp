// The tile builder and its checks: motionpatch._core.build_tile(...),
// check_tile, random_walk, and helpers the tests compare with NumPy/networkx.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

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

namespace py = pybind11;

namespace {

const mp::Patch& tile_of(const mp::Library& lib, int patch) {
  if (patch < 0 || patch >= static_cast<int>(lib.patches.size())) throw mp::Error("patch index out of range");
  return lib.patches[static_cast<size_t>(patch)];
}

py::array_t<double> to_array(const std::vector<double>& v) {
  return py::array_t<double>(static_cast<py::ssize_t>(v.size()), v.data());
}

}  // namespace

MP_BINDINGS(build) {
  const mp::TileParams d;
  const mp::SimilarityParams ds = mp::TileBuildOptions::tile_similarity_defaults();
  m.def("build_tile",
        [](const mp::Database& db, double size, const std::string& name, const std::string& motion_type, double fps,
           int grid_offsets, bool symmetry, double corner_margin, double max_position_edit,
           double position_edit_per_metre, double max_heading_edit, double heading_edit_per_metre, double min_length,
           double max_duration, double inside_tolerance, int max_jumps, int jump_window, int jump_fanout,
           int max_starts, bool local_minima_only, int max_connections_per_side, bool require_omni, bool keep_largest_scc, double similarity_threshold,
           double velocity_weight, double root_velocity_weight, int top_k, int threads,
           const mp::SimilarityIndex* similar, py::object progress) {
          mp::TileBuildOptions o;
          mp::TileParams& p = o.tile;
          p.size = size;
          p.name = name;
          p.motion_type = motion_type;
          p.fps = fps;
          p.grid_offsets = grid_offsets;
          p.symmetry = symmetry;
          p.corner_margin = corner_margin;
          p.max_position_edit = max_position_edit;
          p.position_edit_per_metre = position_edit_per_metre;
          p.max_heading_edit = max_heading_edit;
          p.heading_edit_per_metre = heading_edit_per_metre;
          p.min_length = min_length;
          p.max_duration = max_duration;
          p.inside_tolerance = inside_tolerance;
          p.max_jumps = max_jumps;
          p.jump_window = jump_window;
          p.jump_fanout = jump_fanout;
          p.max_starts = max_starts;
          p.local_minima_only = local_minima_only;
          p.max_connections_per_side = max_connections_per_side;
          p.require_omni = require_omni;
          p.keep_largest_scc = keep_largest_scc;
          p.threads = threads;
          o.similarity.threshold = similarity_threshold;
          o.similarity.velocity_weight = velocity_weight;
          o.similarity.root_velocity_weight = root_velocity_weight;
          o.similarity.top_k = top_k;
          o.similarity.threads = threads;
          mp::py::PyProgress prog(progress);
          py::gil_scoped_release release;
          if (similar) return mp::build_tile_with_similarity(db, *similar, o, &prog);
          return mp::build_tile(db, o, &prog);
        },
        py::arg("db"), py::arg("size") = d.size, py::arg("name") = d.name, py::arg("motion_type") = d.motion_type,
        py::arg("fps") = d.fps, py::arg("grid_offsets") = d.grid_offsets, py::arg("symmetry") = d.symmetry,
        py::arg("corner_margin") = d.corner_margin, py::arg("max_position_edit") = d.max_position_edit,
        py::arg("position_edit_per_metre") = d.position_edit_per_metre,
        py::arg("max_heading_edit") = d.max_heading_edit, py::arg("heading_edit_per_metre") = d.heading_edit_per_metre,
        py::arg("min_length") = d.min_length, py::arg("max_duration") = d.max_duration,
        py::arg("inside_tolerance") = d.inside_tolerance, py::arg("max_jumps") = d.max_jumps,
        py::arg("jump_window") = d.jump_window, py::arg("jump_fanout") = d.jump_fanout,
        py::arg("max_starts") = d.max_starts, py::arg("local_minima_only") = d.local_minima_only,
        py::arg("max_connections_per_side") = d.max_connections_per_side, py::arg("require_omni") = d.require_omni,
        py::arg("keep_largest_scc") = d.keep_largest_scc, py::arg("similarity_threshold") = ds.threshold,
        py::arg("velocity_weight") = ds.velocity_weight, py::arg("root_velocity_weight") = ds.root_velocity_weight,
        py::arg("top_k") = ds.top_k, py::arg("threads") = 0, py::arg("similarity") = nullptr,
        py::arg("progress") = py::none(),
        "Build one square tile (native/tiles/tile_params.h documents every parameter). `db` in metres.");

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
                                     std::vector<int> conn_exit, bool require_omni, bool keep_largest_scc) {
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
     py::arg("require_omni") = true, py::arg("keep_largest_scc") = true,
     "The builder's pruning on a bare graph (exit i's partner is entry i).");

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
