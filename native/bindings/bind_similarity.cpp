// Frame similarity: motionpatch.similarity(db, ...) -> SimilarityIndex with
// NumPy views of its CSR arrays; motionpatch.frame_distance(db, a, b, ...).
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <optional>

#include "bindings/py_progress.h"
#include "bindings/registry.h"
#include "similarity/similarity.h"

namespace py = pybind11;

namespace {

template <typename T>
py::array view_of(py::object owner, const std::vector<T>& v) {
  return py::array(py::dtype::of<T>(), {static_cast<py::ssize_t>(v.size())}, {static_cast<py::ssize_t>(sizeof(T))},
                   v.data(), owner);
}

mp::SimilarityParams make_params(double threshold, std::vector<double> weights, std::vector<std::string> ignored,
                                 double velocity_weight, double root_velocity_weight, int top_k, int exclude_window,
                                 int threads, bool brute_force = false) {
  mp::SimilarityParams p;
  p.brute_force = brute_force;
  p.threshold = threshold;
  p.joint_weights = std::move(weights);
  p.ignored_joints = std::move(ignored);
  p.velocity_weight = velocity_weight;
  p.root_velocity_weight = root_velocity_weight;
  p.top_k = top_k;
  p.exclude_window = exclude_window;
  p.threads = threads;
  return p;
}

}  // namespace

MP_BINDINGS(similarity) {
  const mp::SimilarityParams d;
  py::class_<mp::SimilarityIndex>(m, "SimilarityIndex",
                                  "Similar frames in CSR form: the neighbours of frame f are "
                                  "neighbours[offsets[f]:offsets[f+1]] (sorted), distances alongside.")
      .def_property_readonly("offsets", [](py::object self) { return view_of(self, self.cast<mp::SimilarityIndex&>().offsets); })
      .def_property_readonly("neighbours", [](py::object self) { return view_of(self, self.cast<mp::SimilarityIndex&>().neighbours); })
      .def_property_readonly("distances", [](py::object self) { return view_of(self, self.cast<mp::SimilarityIndex&>().distances); })
      .def_property_readonly("frame_count", &mp::SimilarityIndex::frame_count)
      .def_property_readonly("pair_count", &mp::SimilarityIndex::pair_count)
      .def_property_readonly("threshold", [](const mp::SimilarityIndex& s) { return s.params.threshold; })
      .def_property_readonly("joint_weights", [](const mp::SimilarityIndex& s) { return s.params.joint_weights; })
      .def_property_readonly("stats", [](const mp::SimilarityIndex& s) {
        py::dict d;
        d["window_pairs"] = s.stats.window_pairs;
        d["projected_survivors"] = s.stats.projected_survivors;
        d["embedded_survivors"] = s.stats.embedded_survivors;
        d["joints_using_abs"] = s.stats.joints_using_abs;
        d["seconds_features"] = s.stats.seconds_features;
        d["seconds_bounds"] = s.stats.seconds_bounds;
        d["seconds_pairs"] = s.stats.seconds_pairs;
        d["seconds_lists"] = s.stats.seconds_lists;
        return d;
      }, "What the search did: candidate counts per pruning stage and seconds per stage.")
      .def("neighbours_of", [](py::object self, int f) {
        auto& s = self.cast<mp::SimilarityIndex&>();
        if (f < 0 || f >= s.frame_count()) throw py::index_error("frame out of range");
        auto n = view_of(self, s.neighbours);
        return n[py::slice(s.offsets[f], s.offsets[f + 1], 1)];
      })
      .def_property_readonly("listed_count", &mp::SimilarityIndex::listed_count,
                             "Rows holding their lists (all frames unless computed with rows=).")
      .def("row_listed", [](const mp::SimilarityIndex& s, int f) {
        if (f < 0 || f >= s.frame_count()) throw py::index_error("frame out of range");
        return s.row_listed(f);
      }, "Whether frame f's row holds its list (rows= leaves the others empty).")
      .def("__len__", &mp::SimilarityIndex::frame_count);

  m.def("default_joint_weights", [](const mp::Skeleton& s, std::vector<std::string> ignored) {
    return mp::default_joint_weights(s, ignored);
  }, py::arg("skeleton"), py::arg("ignored_joints") = std::vector<std::string>{});

  m.def("similarity", [](const mp::Database& db, double threshold, std::vector<double> weights,
                         std::vector<std::string> ignored, double vw, double rvw, int top_k, int exclude_window,
                         int threads, bool brute_force, std::optional<std::vector<int>> rows, py::object progress) {
    const auto p = make_params(threshold, std::move(weights), std::move(ignored), vw, rvw, top_k, exclude_window, threads,
                               brute_force);
    mp::py::PyProgress prog(progress);
    py::gil_scoped_release release;
    return rows ? mp::compute_similarity_rows(db, p, *rows, &prog) : mp::compute_similarity(db, p, &prog);
  }, py::arg("db"), py::arg("threshold") = d.threshold, py::arg("joint_weights") = std::vector<double>{},
     py::arg("ignored_joints") = std::vector<std::string>{}, py::arg("velocity_weight") = d.velocity_weight,
     py::arg("root_velocity_weight") = d.root_velocity_weight, py::arg("top_k") = d.top_k,
     py::arg("exclude_window") = d.exclude_window, py::arg("threads") = d.threads, py::arg("brute_force") = false, py::arg("rows") = py::none(), py::arg("progress") = py::none(),
     "All similar frame pairs of the database (docs/similarity.md), exactly; with rows= (frame indices) only "
     "those frames' lists, the other rows left empty.");

  m.def("frame_distance", [](const mp::Database& db, int a, int b, std::vector<double> weights,
                             std::vector<std::string> ignored, double vw, double rvw) {
    const auto p = make_params(1.0, std::move(weights), std::move(ignored), vw, rvw, 0, 0, 1);
    return mp::frame_distance(db, a, b, p);
  }, py::arg("db"), py::arg("a"), py::arg("b"), py::arg("joint_weights") = std::vector<double>{},
     py::arg("ignored_joints") = std::vector<std::string>{}, py::arg("velocity_weight") = d.velocity_weight,
     py::arg("root_velocity_weight") = d.root_velocity_weight,
     "D(a, b) in weighted radians (docs/similarity.md).");
}
