// The patch library: motionpatch.Library / Patch / LibraryMotion, the file
// (save, load_library, bytes), merging two libraries and a constructor path
// for synthetic libraries.
// Entries, exits, connections and samples cross as NumPy structured arrays
// (PORTAL_DTYPE, CONNECTION_DTYPE, SAMPLE_DTYPE); patches cross by value
// (lib.patches is a snapshot; change a patch and put it back with
// lib.set_patch(i, p) or lib.add_patch(p)).
#include <cmath>
#include <functional>

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "bindings/registry.h"
#include "bindings/skeleton_arrays.h"
#include "common/error.h"
#include "library/library_file.h"
#include "library/library_database.h"
#include "library/library_merge.h"

namespace py = pybind11;
using mp::Library;
using mp::Patch;

namespace {

template <typename T>
struct Field {
  const char* name;
  const char* dtype;  // NumPy type code
  std::function<double(const T&)> get;
  std::function<void(T&, double)> set;
};

const std::vector<Field<mp::Portal>>& portal_fields() {
  using P = mp::Portal;
  static const std::vector<Field<P>> f = {
      {"side", "u1", [](const P& p) { return static_cast<double>(p.side); },
       [](P& p, double v) {
         if (!(v >= 0 && v <= 4)) throw mp::Error("portal side must be 0..4 (South, East, North, West, Face)");
         p.side = static_cast<mp::Side>(static_cast<int>(v));
       }},
      {"face", "i4", [](const P& p) { return p.face; }, [](P& p, double v) { p.face = static_cast<std::int32_t>(v); }},
      {"x", "f4", [](const P& p) { return p.x; }, [](P& p, double v) { p.x = static_cast<float>(v); }},
      {"y", "f4", [](const P& p) { return p.y; }, [](P& p, double v) { p.y = static_cast<float>(v); }},
      {"heading", "f4", [](const P& p) { return p.heading; }, [](P& p, double v) { p.heading = static_cast<float>(v); }},
      {"pose_frame", "i4", [](const P& p) { return p.pose_frame; },
       [](P& p, double v) { p.pose_frame = static_cast<std::int32_t>(v); }},
      {"partner", "i4", [](const P& p) { return p.partner; }, [](P& p, double v) { p.partner = static_cast<std::int32_t>(v); }},
  };
  return f;
}

const std::vector<Field<mp::Connection>>& connection_fields() {
  using C = mp::Connection;
  static const std::vector<Field<C>> f = {
      {"entry", "i4", [](const C& c) { return c.entry; }, [](C& c, double v) { c.entry = static_cast<std::int32_t>(v); }},
      {"exit", "i4", [](const C& c) { return c.exit; }, [](C& c, double v) { c.exit = static_cast<std::int32_t>(v); }},
      {"first_sample", "i4", [](const C& c) { return c.first_sample; },
       [](C& c, double v) { c.first_sample = static_cast<std::int32_t>(v); }},
      {"sample_count", "i4", [](const C& c) { return c.sample_count; },
       [](C& c, double v) { c.sample_count = static_cast<std::int32_t>(v); }},
      {"jumps", "i4", [](const C& c) { return c.jumps; }, [](C& c, double v) { c.jumps = static_cast<std::int32_t>(v); }},
      {"edit_dx", "f4", [](const C& c) { return c.edit_dx; }, [](C& c, double v) { c.edit_dx = static_cast<float>(v); }},
      {"edit_dy", "f4", [](const C& c) { return c.edit_dy; }, [](C& c, double v) { c.edit_dy = static_cast<float>(v); }},
      {"edit_dyaw", "f4", [](const C& c) { return c.edit_dyaw; }, [](C& c, double v) { c.edit_dyaw = static_cast<float>(v); }},
      {"valid_masks", "u2", [](const C& c) { return c.valid_masks; },
       [](C& c, double v) { c.valid_masks = static_cast<std::uint16_t>(v); }},
  };
  return f;
}

const std::vector<Field<mp::RootSample>>& sample_fields() {
  using S = mp::RootSample;
  static const std::vector<Field<S>> f = {
      {"frame", "i4", [](const S& s) { return s.frame; }, [](S& s, double v) { s.frame = static_cast<std::int32_t>(v); }},
      {"x", "f4", [](const S& s) { return s.x; }, [](S& s, double v) { s.x = static_cast<float>(v); }},
      {"y", "f4", [](const S& s) { return s.y; }, [](S& s, double v) { s.y = static_cast<float>(v); }},
      {"yaw", "f4", [](const S& s) { return s.yaw; }, [](S& s, double v) { s.yaw = static_cast<float>(v); }},
  };
  return f;
}

template <typename T>
py::object dtype_of(const std::vector<Field<T>>& fields) {
  py::list spec;
  for (const auto& f : fields) spec.append(py::make_tuple(f.name, f.dtype));
  return py::module_::import("numpy").attr("dtype")(spec);
}

template <typename T>
py::object to_structured(const std::vector<T>& items, const std::vector<Field<T>>& fields) {
  py::object np = py::module_::import("numpy");
  py::object out = np.attr("zeros")(items.size(), dtype_of(fields));
  for (const auto& f : fields) {
    py::array_t<double> col(static_cast<py::ssize_t>(items.size()));
    double* d = col.mutable_data();
    for (size_t i = 0; i < items.size(); ++i) d[i] = f.get(items[i]);
    out[py::str(f.name)] = col;
  }
  return out;
}

// Any object indexable by field name (structured array, dict of arrays);
// missing fields keep the C++ defaults.
template <typename T>
std::vector<T> from_structured(py::object obj, const std::vector<Field<T>>& fields, const char* what) {
  using Column = py::array_t<double, py::array::c_style | py::array::forcecast>;
  std::vector<Column> cols(fields.size());
  std::vector<bool> present(fields.size(), false);
  py::ssize_t n = -1;
  for (size_t k = 0; k < fields.size(); ++k) {
    py::object col;
    try {
      col = obj[py::str(fields[k].name)];
    } catch (py::error_already_set&) {
      continue;  // missing field
    }
    Column c = Column::ensure(col);
    if (!c) throw mp::Error(std::string(what) + ": field '" + fields[k].name + "' is not numeric");
    c = c.attr("ravel")();
    if (n >= 0 && c.size() != n) throw mp::Error(std::string(what) + ": fields have different lengths");
    n = c.size();
    cols[k] = c;
    present[k] = true;
  }
  if (n < 0) n = static_cast<py::ssize_t>(py::len(obj));  // e.g. an empty list
  std::vector<T> out(static_cast<size_t>(n));
  for (size_t k = 0; k < fields.size(); ++k) {
    if (!present[k]) continue;
    const double* d = cols[k].data();
    for (py::ssize_t i = 0; i < n; ++i) {
      if (!std::isfinite(d[i]) && fields[k].dtype[0] != 'f')
        throw mp::Error(std::string(what) + ": field '" + fields[k].name + "' must hold integers");
      fields[k].set(out[static_cast<size_t>(i)], d[i]);
    }
  }
  return out;
}

const char* kind_name(mp::PatchKind k) {
  switch (k) {
    case mp::PatchKind::Tile: return "tile";
    case mp::PatchKind::Prop: return "prop";
    case mp::PatchKind::ExtensibleEnd: return "extensible_end";
    case mp::PatchKind::ExtensibleMiddle: return "extensible_middle";
    case mp::PatchKind::Transition: return "transition";
  }
  return "unknown";
}

mp::PatchKind parse_kind(const std::string& s) {
  for (int k = 0; k <= static_cast<int>(mp::PatchKind::Transition); ++k)
    if (s == kind_name(static_cast<mp::PatchKind>(k))) return static_cast<mp::PatchKind>(k);
  throw mp::Error("patch kind must be tile, prop, extensible_end, extensible_middle or transition, not '" + s + "'");
}

void set_frames(mp::LibraryMotion& m, py::array_t<float, py::array::c_style | py::array::forcecast> rotations,
                py::array_t<float, py::array::c_style | py::array::forcecast> root_offsets) {
  const py::ssize_t J = m.skeleton.size();
  if (rotations.ndim() != 3 || rotations.shape(1) != J || rotations.shape(2) != 4)
    throw mp::Error("motion: rotations must be frames x " + std::to_string(J) + " x 4 (w, x, y, z)");
  const py::ssize_t F = rotations.shape(0);
  if (root_offsets.ndim() != 2 || root_offsets.shape(0) != F || root_offsets.shape(1) != 3)
    throw mp::Error("motion: root_offsets must be frames x 3");
  m.rotations.assign(rotations.data(), rotations.data() + rotations.size());
  m.root_offsets.assign(root_offsets.data(), root_offsets.data() + root_offsets.size());
}

py::array float_view(py::object owner, const std::vector<float>& v, std::vector<py::ssize_t> shape) {
  std::vector<py::ssize_t> strides(shape.size());
  py::ssize_t s = sizeof(float);
  for (size_t i = shape.size(); i-- > 0;) {
    strides[i] = s;
    s *= shape[i];
  }
  py::array a(py::dtype::of<float>(), shape, strides, v.data(), owner);
  // Read-only: writing would bypass validation; use set_frames.
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

py::list solids_to_list(const std::vector<Patch::Solid>& solids) {
  py::list out;
  for (const Patch::Solid& b : solids) out.append(py::make_tuple(b.min_x, b.min_y, b.min_z, b.max_x, b.max_y, b.max_z));
  return out;
}

std::vector<Patch::Solid> solids_from_list(const std::vector<std::vector<float>>& v) {
  std::vector<Patch::Solid> out;
  for (size_t i = 0; i < v.size(); ++i) {
    if (v[i].size() != 6)
      throw mp::Error("patch solids[" + std::to_string(i) + "] must be (min x, min y, min z, max x, max y, max z)");
    out.push_back({v[i][0], v[i][1], v[i][2], v[i][3], v[i][4], v[i][5]});
  }
  return out;
}

void set_size(Patch& p, const std::vector<float>& size) {
  if (size.size() < 2 || size.size() > 3) throw mp::Error("patch size must be (x, y) or (x, y, z)");
  p.size_x = size[0];
  p.size_y = size[1];
  p.size_z = size.size() > 2 ? size[2] : 0.0f;
}

Patch make_patch(const std::string& name, const std::string& kind, const std::string& motion_type,
                 const std::vector<float>& size, int open_sides, int complete_masks, py::object entries,
                 py::object exits, py::object connections, py::object samples) {
  Patch p;
  p.name = name;
  p.kind = parse_kind(kind);
  p.motion_type = motion_type;
  set_size(p, size);
  p.open_sides = static_cast<std::uint8_t>(open_sides);
  p.complete_masks = static_cast<std::uint16_t>(complete_masks);
  if (!entries.is_none()) p.entries = from_structured(entries, portal_fields(), "entries");
  if (!exits.is_none()) p.exits = from_structured(exits, portal_fields(), "exits");
  if (!connections.is_none()) p.connections = from_structured(connections, connection_fields(), "connections");
  if (!samples.is_none()) p.samples = from_structured(samples, sample_fields(), "samples");
  return p;
}

void bind_patch(py::module_& m) {
  py::class_<Patch>(m, "Patch", "One patch (a tile, prop, ...): see native/library/patch.h.")
      .def(py::init(&make_patch),
           py::arg("name") = "", py::arg("kind") = "tile", py::arg("motion_type") = "walk",
           py::arg("size") = std::vector<float>{1.6f, 1.6f, 0.0f}, py::arg("open_sides") = 0xF,
           py::arg("complete_masks") = 0, py::arg("entries") = py::none(), py::arg("exits") = py::none(),
           py::arg("connections") = py::none(), py::arg("samples") = py::none())
      .def_readwrite("name", &Patch::name)
      .def_property("kind", [](const Patch& p) { return kind_name(p.kind); },
                    [](Patch& p, const std::string& s) { p.kind = parse_kind(s); })
      .def_readwrite("motion_type", &Patch::motion_type)
      .def_property("size", [](const Patch& p) { return py::make_tuple(p.size_x, p.size_y, p.size_z); },
                    &set_size)
      .def_property("solid",
                    [](const Patch& p) {
                      const Patch::Solid& b = p.solid;
                      return py::make_tuple(b.min_x, b.min_y, b.min_z, b.max_x, b.max_y, b.max_z);
                    },
                    [](Patch& p, std::vector<float> v) {
                      if (v.size() != 6) throw mp::Error("patch solid must be (min x, min y, min z, max x, max y, max z)");
                      p.solid = {v[0], v[1], v[2], v[3], v[4], v[5]};
                    },
                    "Props: the prop's solid in the patch frame (min x, min y, min z, max x, max y, max z) [m]; "
                    "zeros for tiles.")
      .def_property("solids", [](const Patch& p) { return solids_to_list(p.solids); },
                    [](Patch& p, const std::vector<std::vector<float>>& v) { p.solids = solids_from_list(v); },
                    "Props: the prop's solid as boxes in the patch frame, each (min x, min y, min z, max x, max y, "
                    "max z) [m] (a two-level step is two boxes); empty = the one box `solid`.")
      .def("solid_boxes", [](const Patch& p) { return solids_to_list(mp::solid_boxes(p)); },
           "The boxes every check against the prop uses: `solids`, else `solid` alone, nothing for tiles.")
      .def_readwrite("open_sides", &Patch::open_sides)
      .def_readwrite("complete_masks", &Patch::complete_masks)
      .def_property("entries", [](const Patch& p) { return to_structured(p.entries, portal_fields()); },
                    [](Patch& p, py::object a) { p.entries = from_structured(a, portal_fields(), "entries"); })
      .def_property("exits", [](const Patch& p) { return to_structured(p.exits, portal_fields()); },
                    [](Patch& p, py::object a) { p.exits = from_structured(a, portal_fields(), "exits"); })
      .def_property("connections", [](const Patch& p) { return to_structured(p.connections, connection_fields()); },
                    [](Patch& p, py::object a) { p.connections = from_structured(a, connection_fields(), "connections"); })
      .def_property("samples", [](const Patch& p) { return to_structured(p.samples, sample_fields()); },
                    [](Patch& p, py::object a) { p.samples = from_structured(a, sample_fields(), "samples"); })
      .def("__repr__", [](const Patch& p) {
        return "<Patch '" + p.name + "' " + kind_name(p.kind) + " " + p.motion_type + ": " +
               std::to_string(p.entries.size()) + " entries, " + std::to_string(p.exits.size()) + " exits, " +
               std::to_string(p.connections.size()) + " connections>";
      });
}

void bind_library_motion(py::module_& m) {
  py::class_<mp::LibraryMotion>(m, "LibraryMotion", "The compact motion the patches play.")
      .def_readwrite("skeleton", &mp::LibraryMotion::skeleton)
      .def_readwrite("fps", &mp::LibraryMotion::fps)
      .def_readwrite("sources", &mp::LibraryMotion::sources)
      .def_property_readonly("frame_count", &mp::LibraryMotion::frame_count)
      .def_property_readonly("joint_names", [](const mp::LibraryMotion& m) { return m.skeleton.names(); })
      .def_property_readonly("parents", [](const mp::LibraryMotion& m) { return m.skeleton.parents(); })
      .def_property_readonly("rotations", [](py::object self) {
        auto& mo = self.cast<mp::LibraryMotion&>();
        return float_view(self, mo.rotations, {mo.frame_count(), mo.skeleton.size(), 4});
      }, "frames x joints x 4 (w, x, y, z) float32, a read-only view (replaced by set_frames).")
      .def_property_readonly("root_offsets", [](py::object self) {
        auto& mo = self.cast<mp::LibraryMotion&>();
        return float_view(self, mo.root_offsets, {mo.frame_count(), 3});
      }, "frames x 3 float32 root offsets in the pelvis ground frame [m], a read-only view.")
      .def("set_skeleton", [](mp::LibraryMotion& m, const std::vector<std::string>& names, const std::vector<int>& parents,
                              py::array_t<double, py::array::c_style | py::array::forcecast> offsets) {
        m.skeleton = mp::bindings::skeleton_from_py(names, parents, offsets, py::none());
        m.rotations.clear();
        m.root_offsets.clear();
      }, py::arg("joint_names"), py::arg("parents"), py::arg("offsets"))
      .def("set_frames", &set_frames, py::arg("rotations"), py::arg("root_offsets"),
           "Replace the frames (earlier rotations/root_offsets views become invalid).");
}

void bind_library_class(py::module_& m) {
  py::class_<Library>(m, "Library", "A patch library (native/library/patch.h) and its file (.mpl).")
      .def(py::init<>())
      .def_static("from_arrays", [](const std::vector<std::string>& names, const std::vector<int>& parents,
                                    py::array_t<double, py::array::c_style | py::array::forcecast> offsets, double fps,
                                    py::array_t<float, py::array::c_style | py::array::forcecast> rotations,
                                    py::array_t<float, py::array::c_style | py::array::forcecast> root_offsets,
                                    const std::vector<Patch>& patches, const std::string& build_info,
                                    const std::vector<std::string>& sources) {
        Library lib;
        lib.motion.skeleton = mp::bindings::skeleton_from_py(names, parents, offsets, py::none());
        lib.motion.fps = fps;
        set_frames(lib.motion, rotations, root_offsets);
        lib.motion.sources = sources;
        lib.patches = patches;
        lib.build_info = build_info;
        mp::validate_library(lib, "Library.from_arrays");
        return lib;
      }, py::arg("joint_names"), py::arg("parents"), py::arg("offsets"), py::arg("fps"), py::arg("rotations"),
         py::arg("root_offsets"), py::arg("patches") = std::vector<Patch>{}, py::arg("build_info") = "",
         py::arg("sources") = std::vector<std::string>{},
         "A library from plain arrays (synthetic libraries for tests); validated.")
      .def_property("motion", [](Library& l) -> mp::LibraryMotion& { return l.motion; },
                    [](Library& l, const mp::LibraryMotion& mo) { l.motion = mo; }, py::return_value_policy::reference_internal)
      .def_readwrite("build_info", &Library::build_info)
      .def_property_readonly("patches", [](const Library& l) { return l.patches; }, "A snapshot (copies) of the patches.")
      .def_property_readonly("patch_count", [](const Library& l) { return l.patches.size(); })
      .def("patch", [](const Library& l, int i) {
        if (i < 0 || i >= static_cast<int>(l.patches.size())) throw py::index_error("patch index out of range");
        return l.patches[static_cast<size_t>(i)];
      })
      .def("add_patch", [](Library& l, const Patch& p) { l.patches.push_back(p); })
      .def("set_patch", [](Library& l, int i, const Patch& p) {
        if (i < 0 || i >= static_cast<int>(l.patches.size())) throw py::index_error("patch index out of range");
        l.patches[static_cast<size_t>(i)] = p;
      })
      .def("validate", [](const Library& l) { mp::validate_library(l, "library"); })
      .def("save", [](const Library& l, const std::string& path) {
        py::gil_scoped_release release;
        mp::save_library(l, path);
      }, py::arg("path"))
      .def("to_bytes", [](const Library& l) { return py::bytes(mp::library_to_bytes(l)); })
      .def_static("from_bytes", [](const py::bytes& b, const std::string& source) {
        std::string s = b;
        py::gil_scoped_release release;
        return mp::library_from_bytes(s, source);
      }, py::arg("data"), py::arg("source") = "<bytes>")
      .def("__repr__", [](const Library& l) {
        return "<Library: " + std::to_string(l.patches.size()) + " patches, " + std::to_string(l.motion.frame_count()) +
               " frames>";
      });
}

// Library files, merging and a library's frames as a Database.
void bind_library_functions(py::module_& m) {
  m.def("load_library", [](const std::string& path) {
    py::gil_scoped_release release;
    return mp::load_library(path);
  }, py::arg("path"));
  m.def("merge_libraries", [](const Library* existing, const Library& added) {
    py::gil_scoped_release release;
    return mp::merge_libraries(existing, added);
  }, py::arg("existing").none(true), py::arg("added"),
     "`added`'s patches put into `existing` (None: `added`): same-named patches replaced in place and the frames "
     "only they played dropped, new frames appended and re-indexed, root offsets refolded onto the library's "
     "skeleton (native/library/library_merge.h).");
  m.def("library_database", [](const Library& lib, const std::string& name, const py::object& frames) {
    const std::vector<int> pick = frames.is_none() ? std::vector<int>{} : frames.cast<std::vector<int>>();
    py::gil_scoped_release release;
    return mp::library_database(lib, pick, name);
  }, py::arg("library"), py::arg("name") = "<library>", py::arg("frames") = py::none(),
     "The library frames `frames` (None: all) as a Database on its skeleton, file axes "
     "(native/library/library_database.h).");
  m.def("save_library", [](const Library& l, const std::string& path) {
    py::gil_scoped_release release;
    mp::save_library(l, path);
  }, py::arg("library"), py::arg("path"));
}

}  // namespace

MP_BINDINGS_ORDERED(library, 20) {
  m.attr("LIBRARY_FORMAT_VERSION") = mp::kLibraryFormatVersion;
  m.attr("PORTAL_DTYPE") = dtype_of(portal_fields());
  m.attr("CONNECTION_DTYPE") = dtype_of(connection_fields());
  m.attr("SAMPLE_DTYPE") = dtype_of(sample_fields());
  bind_patch(m);
  bind_library_motion(m);
  bind_library_class(m);
  bind_library_functions(m);
}
