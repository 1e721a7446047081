// Skeleton and Database: frame data are exposed as NumPy views into the C++
// buffers (no copies); the view keeps its Database alive.
#include <algorithm>

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "bindings/registry.h"
#include "bindings/skeleton_arrays.h"
#include "common/error.h"
#include "io/bvh.h"
#include "io/bvh_files.h"
#include "motion/database.h"
#include "motion/quat_arrays.h"

namespace py = pybind11;
using mp::Database;

namespace {

py::array view(py::object owner, double* data, std::vector<py::ssize_t> shape, std::vector<py::ssize_t> strides) {
  return py::array(py::dtype::of<double>(), std::move(shape), std::move(strides), data, owner);
}

mp::PositionMode parse_mode(const std::string& s) {
  if (s == "replace") return mp::PositionMode::Replace;
  if (s == "add") return mp::PositionMode::Add;
  throw mp::Error("position_mode must be 'replace' or 'add', not '" + s + "'");
}

using mp::bindings::DoubleArray;

// The rows of `a`, which must be N x inner[0] x ..., or an error naming it.
py::ssize_t rows_of(const DoubleArray& a, const std::vector<py::ssize_t>& inner, const std::string& what) {
  bool ok = a.ndim() == static_cast<py::ssize_t>(inner.size()) + 1;
  for (size_t k = 0; ok && k < inner.size(); ++k) ok = a.shape(static_cast<py::ssize_t>(k) + 1) == inner[k];
  if (ok) return a.shape(0);
  std::string want = "N", got = a.ndim() ? "" : "a scalar";
  for (py::ssize_t k : inner) want += " x " + std::to_string(k);
  for (py::ssize_t k = 0; k < a.ndim(); ++k) got += (k ? " x " : "") + std::to_string(a.shape(k));
  throw mp::Error(what + " must be " + want + ", not " + got);
}

// A new N x shape... array filled by fill(data) without the GIL.
template <typename Fill>
py::array_t<double> filled(py::ssize_t n, std::vector<py::ssize_t> shape, Fill&& fill) {
  shape.insert(shape.begin(), n);
  py::array_t<double> out(shape);
  double* data = out.mutable_data();
  py::gil_scoped_release release;
  fill(data);
  return out;
}

void bind_skeleton(py::module_& m) {
  py::class_<mp::Skeleton>(m, "Skeleton")
      .def_property_readonly("joint_names", &mp::Skeleton::names)
      .def_property_readonly("parents", [](const mp::Skeleton& s) {
        auto p = s.parents();
        return py::array_t<int>(static_cast<py::ssize_t>(p.size()), p.data());
      })
      .def_property_readonly("offsets", [](const mp::Skeleton& s) {
        py::array_t<double> a({s.size(), 3});
        auto r = a.mutable_unchecked<2>();
        for (int j = 0; j < s.size(); ++j)
          for (int k = 0; k < 3; ++k) r(j, k) = s.joints[j].offset[k];
        return a;
      })
      .def_property_readonly("end_sites", [](const mp::Skeleton& s) {
        // joints x 3, NaN where a joint has no End Site.
        py::array_t<double> a({s.size(), 3});
        auto r = a.mutable_unchecked<2>();
        for (int j = 0; j < s.size(); ++j)
          for (int k = 0; k < 3; ++k) r(j, k) = s.joints[j].has_end_site ? s.joints[j].end_site[k] : NAN;
        return a;
      })
      .def_property_readonly("channels", [](const mp::Skeleton& s) {
        std::vector<std::vector<std::string>> out;
        for (const auto& j : s.joints) {
          std::vector<std::string> c;
          for (auto ch : j.channels) c.push_back(mp::channel_name(ch));
          out.push_back(c);
        }
        return out;
      })
      .def_property_readonly("pelvis", &mp::Skeleton::pelvis)
      .def("find", &mp::Skeleton::find)
      .def("__len__", &mp::Skeleton::size);
}

void bind_database(py::module_& m) {
  py::class_<Database>(m, "Database")
      .def_readonly("skeleton", &Database::skeleton)
      .def_readonly("fps", &Database::fps)
      .def_property_readonly("frame_count", &Database::frame_count)
      .def_property_readonly("joint_count", &Database::joint_count)
      .def_property_readonly("joint_names", [](const Database& d) { return d.skeleton.names(); })
      .def_property_readonly("parents", [](const Database& d) {
        auto p = d.skeleton.parents();
        return py::array_t<int>(static_cast<py::ssize_t>(p.size()), p.data());
      })
      .def_property_readonly("position_mode", [](const Database& d) {
        return d.position_mode == mp::PositionMode::Replace ? "replace" : "add";
      })
      .def_property_readonly("takes", [](const Database& d) {
        py::list out;
        for (const auto& t : d.takes) out.append(py::make_tuple(t.source, t.first_frame, t.frame_count));
        return out;
      }, "List of (source file, first frame, frame count).")
      .def_property_readonly("local_rotations", [](py::object self) {
        auto& d = self.cast<Database&>();
        const py::ssize_t J = d.joint_count(), s = sizeof(double);
        return view(self, d.rotations.data(), {d.frame_count(), J, 4}, {J * 4 * s, 4 * s, s});
      }, "frames x joints x 4 (w, x, y, z) local rotations, a writable view.")
      .def_property_readonly("local_translations", [](py::object self) {
        auto& d = self.cast<Database&>();
        const py::ssize_t J = d.joint_count(), s = sizeof(double);
        return view(self, d.translations.data(), {d.frame_count(), J, 3}, {J * 3 * s, 3 * s, s});
      }, "frames x joints x 3 local translations (file axes), a writable view.")
      .def_property_readonly("root_positions", [](py::object self) {
        auto& d = self.cast<Database&>();
        const py::ssize_t J = d.joint_count(), s = sizeof(double);
        return view(self, d.translations.data(), {d.frame_count(), 3}, {J * 3 * s, s});
      }, "frames x 3 root joint translation (file axes), a view.")
      .def("world_positions", [](const Database& d, bool z_up) {
        py::array_t<double> a({d.frame_count(), d.joint_count(), 3});
        {
          py::gil_scoped_release release;
          mp::forward_kinematics_all(d, z_up, a.mutable_data(), nullptr);
        }
        return a;
      }, py::arg("z_up") = true,
         "frames x joints x 3 joint positions; z_up=True gives Blender's axes as its BVH importer places the armature.")
      .def("world_rotations", [](const Database& d, bool z_up) {
        py::array_t<double> a({d.frame_count(), d.joint_count(), 4});
        {
          py::gil_scoped_release release;
          mp::forward_kinematics_all(d, z_up, nullptr, a.mutable_data());
        }
        return a;
      }, py::arg("z_up") = true)
      .def("resample", [](const Database& d, double fps) { return mp::resample(d, fps); }, py::arg("fps"))
      .def("scaled", [](const Database& d, double f) { Database c = d; c.scale(f); return c; }, py::arg("factor"))
      .def("copy", [](const Database& d) { return Database(d); })
      .def("append", &Database::append)
      .def("validate", &Database::validate)
      .def("write_bvh", [](const Database& d, const std::string& path, int take, double scale) {
        mp::write_bvh(d, path, take, scale);
      }, py::arg("path"), py::arg("take") = -1, py::arg("scale") = 1.0)
      .def("to_bvh_text", [](const Database& d, int first, int count, double scale) {
        return mp::format_bvh(d, first, count < 0 ? d.frame_count() - first : count, scale);
      }, py::arg("first") = 0, py::arg("count") = -1, py::arg("scale") = 1.0);
}

void bind_bvh_reading(py::module_& m) {
  m.def("read_bvh", [](const std::string& path, double scale, const std::string& mode, int threads) {
    mp::BvhOptions o;
    o.scale = scale;
    o.position_mode = parse_mode(mode);
    o.threads = threads;
    py::gil_scoped_release release;
    return mp::read_bvh(path, o);
  }, py::arg("path"), py::arg("scale") = 1.0, py::arg("position_mode") = "replace", py::arg("threads") = 0);

  m.def("parse_bvh", [](const std::string& text, const std::string& source, double scale, const std::string& mode) {
    mp::BvhOptions o;
    o.scale = scale;
    o.position_mode = parse_mode(mode);
    py::gil_scoped_release release;
    return mp::parse_bvh(text, source, o);
  }, py::arg("text"), py::arg("source") = "<string>", py::arg("scale") = 1.0, py::arg("position_mode") = "replace");

  m.def("load_bvh_files", [](const std::vector<std::string>& paths, double scale, const std::string& mode,
                             double target_fps) {
    mp::LoadOptions o;
    o.bvh.scale = scale;
    o.bvh.position_mode = parse_mode(mode);
    o.target_fps = target_fps;
    py::gil_scoped_release release;
    return mp::load_bvh_files(paths, o);
  }, py::arg("paths"), py::arg("scale") = 1.0, py::arg("position_mode") = "replace", py::arg("target_fps") = 0.0);
}

// Skeletons and databases made from arrays (synthetic data, the add-on's crowd).
void bind_motion_from_arrays(py::module_& m) {
  m.def("make_skeleton", [](const std::vector<std::string>& names, const std::vector<int>& parents,
                            mp::bindings::DoubleArray offsets, py::object end_sites, const std::string& root_channels,
                            const std::string& joint_channels) {
    return mp::bindings::skeleton_from_py(names, parents, offsets, end_sites, root_channels, joint_channels);
  }, py::arg("names"), py::arg("parents"), py::arg("offsets"), py::arg("end_sites") = py::none(),
     py::arg("root_channels") = "XpYpZpZrXrYr", py::arg("joint_channels") = "ZrXrYr",
     "A Skeleton from arrays (parents first; end_sites joints x 3 with NaN rows where a joint has none, or None).");

  m.def("same_frame_rate", &mp::same_frame_rate, py::arg("a"), py::arg("b"),
        "Whether two frame rates agree within the precision BVH frame times are written with (relative 1e-4: "
        "0.0333333 s and 0.033333 s are both 30 fps); the one rate tolerance every merge and resample check uses.");
  m.def("rest_database", &mp::rest_database, py::arg("skeleton"), py::arg("fps") = 30.0,
        "One frame of the skeleton in its rest pose: lets a skeleton be written as BVH.");

  // Lets the Blender add-on hand the crowd runtime's output (one take per
  // character) to the retargeting core without a BVH round trip.
  m.def("database_from_arrays", [](const mp::Skeleton& skeleton, mp::bindings::DoubleArray rotations, mp::bindings::DoubleArray translations, double fps,
                                   const std::vector<std::pair<std::string, int>>& takes) {
    const py::ssize_t J = skeleton.size();
    mp::require(rotations.ndim() == 3 && rotations.shape(1) == J && rotations.shape(2) == 4,
                "database_from_arrays: rotations must be frames x " + std::to_string(J) + " x 4 (w, x, y, z)");
    const py::ssize_t F = rotations.shape(0);
    mp::require(translations.ndim() == 3 && translations.shape(0) == F && translations.shape(1) == J &&
                    translations.shape(2) == 3,
                "database_from_arrays: translations must be " + std::to_string(F) + " x " + std::to_string(J) +
                    " x 3 (local, file axes)");
    mp::require(fps > 0.0, "database_from_arrays: fps must be positive");
    mp::Database d;
    d.skeleton = skeleton;
    d.fps = fps;
    d.resize_frames(static_cast<int>(F));
    std::copy(rotations.data(), rotations.data() + F * J * 4, d.rotations.begin());
    std::copy(translations.data(), translations.data() + F * J * 3, d.translations.begin());
    int first = 0;
    for (const auto& [name, count] : takes) {
      mp::require(count > 0, "database_from_arrays: take '" + name + "' has no frames");
      d.takes.push_back({name, first, count});
      first += count;
    }
    mp::require(first == F, "database_from_arrays: the takes cover " + std::to_string(first) + " frames, the arrays " +
                                std::to_string(F));
    d.validate();
    return d;
  }, py::arg("skeleton"), py::arg("rotations"), py::arg("translations"), py::arg("fps"), py::arg("takes"),
     "A Database from arrays: rotations F x J x 4 local (w, x, y, z), translations F x J x 3 local (file axes), "
     "takes [(name, frame count)] in order covering all frames.");
}

// Quaternion arithmetic over arrays (native/motion/quat_arrays.h), for
// motionpatch.pose_math: rows of (w, x, y, z), vectors and 3x3 matrices.
void bind_quaternions(py::module_& m) {
  m.def("quat_multiply", [](const DoubleArray& a, const DoubleArray& b) {
    const py::ssize_t n = rows_of(a, {4}, "quat_multiply: a");
    mp::require(rows_of(b, {4}, "quat_multiply: b") == n, "quat_multiply: a and b must hold as many quaternions");
    return filled(n, {4}, [&](double* o) { mp::quat_multiply_n(a.data(), b.data(), o, n); });
  }, py::arg("a"), py::arg("b"), "N x 4 Hamilton products a * b (b's rotation first).");
  m.def("quat_rotate", [](const DoubleArray& q, const DoubleArray& v) {
    const py::ssize_t n = rows_of(q, {4}, "quat_rotate: q");
    mp::require(rows_of(v, {3}, "quat_rotate: v") == n, "quat_rotate: q and v must have as many rows");
    return filled(n, {3}, [&](double* o) { mp::quat_rotate_n(q.data(), v.data(), o, n); });
  }, py::arg("q"), py::arg("v"), "N x 3: each vector turned by its unit quaternion.");
  m.def("quat_to_matrix", [](const DoubleArray& q) {
    const py::ssize_t n = rows_of(q, {4}, "quat_to_matrix: q");
    return filled(n, {3, 3}, [&](double* o) { mp::quat_to_matrix_n(q.data(), o, n); });
  }, py::arg("q"), "N x 3 x 3 rotation matrices (acting on column vectors) of unit quaternions.");
  m.def("quat_from_matrix", [](const DoubleArray& mat) {
    const py::ssize_t n = rows_of(mat, {3, 3}, "quat_from_matrix: m");
    return filled(n, {4}, [&](double* o) { mp::quat_from_matrix_n(mat.data(), o, n); });
  }, py::arg("m"), "N x 4 unit quaternions (w >= 0) of N x 3 x 3 rotation matrices.");
  m.def("quat_make_continuous", [](const DoubleArray& q) {
    const py::ssize_t steps = q.ndim() == 3 ? q.shape(0) : 0, count = q.ndim() == 3 ? q.shape(1) : 0;
    mp::require(q.ndim() == 3 && q.shape(2) == 4, "quat_make_continuous: q must be steps x count x 4");
    return filled(steps, {count, 4}, [&](double* o) {
      std::copy(q.data(), q.data() + steps * count * 4, o);
      mp::quat_make_continuous(o, steps, count);
    });
  }, py::arg("q"), "steps x count x 4, signs flipped along the steps so consecutive dot products are >= 0.");
  m.def("pose_rotations", [](const DoubleArray& local, const DoubleArray& rest) {
    const py::ssize_t joints = rows_of(rest, {3, 3}, "pose_rotations: rest");
    const py::ssize_t n = rows_of(local, {joints, 4}, "pose_rotations: local");
    return filled(n, {joints, 4}, [&](double* o) { mp::pose_rotations_n(local.data(), rest.data(), o, n, joints); });
  }, py::arg("local"), py::arg("rest"),
     "N x J x 4 Blender pose-bone rotations r^-1 * local * r, r the rotation of each joint's rest matrix (J x 3 x 3, "
     "file axes), as its BVH importer computes them.");
}

}  // namespace

MP_BINDINGS_ORDERED(motion, 10) {
  bind_skeleton(m);
  bind_database(m);
  bind_bvh_reading(m);
  bind_motion_from_arrays(m);
  bind_quaternions(m);
}
