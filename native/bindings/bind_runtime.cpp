// The crowd runtime: motionpatch._core.CrowdCore (wrapped by
// motionpatch.crowd.Crowd). Step writes into caller-owned float32 NumPy
// arrays with the GIL released; no per-frame Python.
#include <pybind11/numpy.h>
#include <map>

#include <pybind11/stl.h>

#include "bindings/registry.h"
#include "common/error.h"
#include "io/exr_image.h"
#include "runtime/crowd.h"

namespace py = pybind11;

namespace {

using FloatArray = py::array_t<float, py::array::c_style>;

mp::Layout make_layout(py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast> types,
                       py::array_t<std::int32_t, py::array::c_style | py::array::forcecast> patches, double x0,
                       double y0) {
  if (types.ndim() != 2) throw mp::Error("layout: cell types must be a 2-D array (height x width)");
  if (patches.ndim() != 2 || patches.shape(0) != types.shape(0) || patches.shape(1) != types.shape(1))
    throw mp::Error("layout: tile indices must have the shape of the cell types");
  mp::Layout l;
  l.height = static_cast<int>(types.shape(0));
  l.width = static_cast<int>(types.shape(1));
  l.origin_x = x0;
  l.origin_y = y0;
  l.cells.resize(static_cast<size_t>(l.width) * static_cast<size_t>(l.height));
  for (size_t c = 0; c < l.cells.size(); ++c) {
    const std::uint8_t t = types.data()[c];
    if (t > 2) throw mp::Error("layout: cell type " + std::to_string(t) + " (0 empty, 1 walkable, 2 forbidden)");
    l.cells[c].type = static_cast<mp::CellType>(t);
    l.cells[c].patch = patches.data()[c];
  }
  return l;
}

py::dict histogram_dict(const mp::Histogram& h) {
  py::dict d;
  d["count"] = h.total;
  d["mean"] = h.mean();
  d["p50"] = h.percentile(0.5);
  d["p95"] = h.percentile(0.95);
  d["max"] = h.max;
  return d;
}

double ratio(double a, double b) { return b > 0 ? a / b : 0.0; }

py::dict stats_dict(const mp::Crowd& c) {
  const mp::CrowdStats& s = c.stats();
  const mp::MotionStats& src = c.source_stats();
  py::dict d;
  d["characters"] = c.characters();
  d["frames"] = s.frames;
  d["character_frames"] = s.character_frames;
  d["seconds"] = s.seconds;
  d["planning_seconds"] = s.planning_seconds;
  d["synthesis_seconds"] = s.synthesis_seconds;
  d["character_frames_per_second"] = s.seconds > 0 ? static_cast<double>(s.character_frames) / s.seconds : 0.0;
  d["ms_per_frame"] = s.frames > 0 ? 1e3 * s.seconds / static_cast<double>(s.frames) : 0.0;
  d["decisions"] = s.decisions;
  d["dead_ends"] = s.dead_ends;
  d["avoidance_radius"] = c.params().avoidance_radius;
  d["encounter_radius"] = c.params().encounter_radius;
  d["avoidance_failures"] = s.avoidance_failures;
  d["close_encounters"] = s.close_encounters;
  d["close_pair_frames"] = s.close_pair_frames;
  d["min_distance"] = s.min_distance < 1e8 ? py::object(py::float_(s.min_distance)) : py::object(py::none());
  d["forbidden_entries"] = s.forbidden_entries;
  d["forbidden_character_frames"] = s.forbidden_character_frames;
  d["junctions"] = s.junctions;
  d["jumps"] = s.jumps;
  d["goal_reached"] = s.goal_reached;
  d["repaints"] = s.repaints;
  if (c.params().measure) {
    py::dict m;
    m["junction_step"] = histogram_dict(s.output.step);
    m["junction_accel"] = histogram_dict(s.output.accel);
    m["source_step"] = histogram_dict(src.step);
    m["source_accel"] = histogram_dict(src.accel);
    m["junction_step_p95_ratio"] = ratio(s.output.step.percentile(0.95), src.step.percentile(0.95));
    m["junction_accel_p95_ratio"] = ratio(s.output.accel.percentile(0.95), src.accel.percentile(0.95));
    m["foot_sliding"] = histogram_dict(s.output.slide);
    m["source_foot_sliding"] = histogram_dict(src.slide);
    m["foot_sliding_ratio"] = ratio(s.output.slide.mean(), src.slide.mean());
    m["contact_fraction"] = s.character_frames > 0 && !c.measure_setup().feet.empty()
                                ? static_cast<double>(s.output.contact_frames) /
                                      (static_cast<double>(s.character_frames) * static_cast<double>(c.measure_setup().feet.size()))
                                : 0.0;
    py::list feet;
    for (int j : c.measure_setup().feet) feet.append(c.world().library().motion.skeleton.joints[static_cast<size_t>(j)].name);
    m["feet"] = feet;
    m["contact_height"] = c.measure_setup().params.contact_height;
    m["contact_speed"] = c.measure_setup().params.contact_speed;
    d["motion"] = m;
  }
  return d;
}

void check_out(const py::object& a, const char* name, const std::vector<py::ssize_t>& shape, float*& ptr) {
  ptr = nullptr;
  if (a.is_none()) return;
  auto arr = py::reinterpret_borrow<py::array>(a);
  if (!py::isinstance<FloatArray>(arr) || !(arr.flags() & py::array::c_style) || !arr.writeable())
    throw mp::Error(std::string(name) + " must be a writable C-contiguous float32 array");
  if (arr.ndim() != static_cast<py::ssize_t>(shape.size())) throw mp::Error(std::string(name) + " has the wrong shape");
  for (size_t i = 0; i < shape.size(); ++i)
    if (arr.shape(static_cast<py::ssize_t>(i)) != shape[i]) throw mp::Error(std::string(name) + " has the wrong shape");
  ptr = static_cast<float*>(arr.mutable_data());
}

}  // namespace

MP_BINDINGS_ORDERED(runtime, 60) {
  py::class_<mp::Crowd>(m, "CrowdCore", "The native crowd (use motionpatch.Crowd).")
      .def(py::init([](const mp::Library& lib, py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast> types,
                       py::array_t<std::int32_t, py::array::c_style | py::array::forcecast> patches, double x0, double y0,
                       int characters, std::uint64_t seed, double avoidance_radius, double encounter_radius,
                       const std::string& behaviour, int goal_cell, std::vector<int> spawn_cells, int goal_detour,
                       int avoid_stride, double blend_halflife, bool measure, int threads, double contact_height,
                       double contact_speed) {
             mp::CrowdParams p;
             p.characters = characters;
             p.seed = seed;
             p.avoidance_radius = avoidance_radius;
             p.encounter_radius = encounter_radius;
             if (behaviour == "wander") p.behaviour = mp::Behaviour::Wander;
             else if (behaviour == "goal") p.behaviour = mp::Behaviour::Goal;
             else throw mp::Error("behaviour must be 'wander' or 'goal', not '" + behaviour + "'");
             p.goal_cell = goal_cell;
             p.spawn_cells = std::move(spawn_cells);
             p.goal_detour = goal_detour;
             p.avoid_stride = avoid_stride;
             p.blend_halflife = blend_halflife;
             p.measure = measure;
             p.threads = threads;
             p.measure_params.contact_height = contact_height;
             p.measure_params.contact_speed = contact_speed;
             mp::Layout layout = make_layout(types, patches, x0, y0);
             py::gil_scoped_release release;
             return std::make_unique<mp::Crowd>(lib, layout, p);
           }),
           py::keep_alive<1, 2>(), py::arg("library"), py::arg("types"), py::arg("patches"), py::arg("x0"),
           py::arg("y0"), py::arg("characters"), py::arg("seed"), py::arg("avoidance_radius"),
           py::arg("encounter_radius"), py::arg("behaviour"), py::arg("goal_cell"), py::arg("spawn_cells"),
           py::arg("goal_detour"), py::arg("avoid_stride"), py::arg("blend_halflife"), py::arg("measure"),
           py::arg("threads"), py::arg("contact_height"), py::arg("contact_speed"))
      .def_property_readonly("characters", &mp::Crowd::characters)
      .def_property_readonly("joints", &mp::Crowd::joints)
      .def_property_readonly("fps", &mp::Crowd::fps)
      .def_property_readonly("frame", &mp::Crowd::frame)
      .def("step", [](mp::Crowd& c, int frames, py::object rotations, py::object roots) {
        float* r = nullptr;
        float* p = nullptr;
        check_out(rotations, "rotations", {c.characters(), frames, c.joints(), 4}, r);
        check_out(roots, "root_positions", {c.characters(), frames, 3}, p);
        py::gil_scoped_release release;
        c.step(frames, r, p);
      }, py::arg("frames"), py::arg("rotations") = py::none(), py::arg("root_positions") = py::none())
      .def("repaint", [](mp::Crowd& c, int i, int j, const std::string& type, int patch) {
        c.repaint(i, j, mp::parse_cell_type(type, "repaint"), patch);
      }, py::arg("i"), py::arg("j"), py::arg("cell_type"), py::arg("patch") = -1)
      .def("set_goal", &mp::Crowd::set_goal)
      .def("stats", &stats_dict)
      .def("reset_stats", &mp::Crowd::reset_stats)
      .def("character_cells", [](const mp::Crowd& c) {
        py::array_t<std::int32_t> a(c.characters());
        for (int k = 0; k < c.characters(); ++k) a.mutable_data()[k] = c.character_cell(k);
        return a;
      })
      .def("ground_positions", [](const mp::Crowd& c) {
        py::array_t<double> a({c.characters(), 2});
        for (int k = 0; k < c.characters(); ++k) c.ground_position(k, a.mutable_data() + 2 * k);
        return a;
      })
      .def("cell_state", [](const mp::Crowd& c) {
        // height x width x 3: requested type, effective type, open-side mask
        const mp::World& w = c.world();
        const int W = w.layout().width, H = w.layout().height;
        py::array_t<std::int32_t> a({H, W, 3});
        auto r = a.mutable_unchecked<3>();
        for (int j = 0; j < H; ++j)
          for (int i = 0; i < W; ++i) {
            const int cell = w.layout().index(i, j);
            r(j, i, 0) = static_cast<int>(w.requested(cell));
            r(j, i, 1) = static_cast<int>(w.effective(cell));
            r(j, i, 2) = w.mask(cell);
          }
        return a;
      })
      .def_property_readonly("cell_size", [](const mp::Crowd& c) { return c.world().cell_size(); })
      .def_property_readonly("bytes_per_character", [](const mp::Crowd& c) {
        // Planning + synthesis state per character (excludes the caller's output arrays).
        const size_t J = static_cast<size_t>(c.joints());
        return 96 + sizeof(float) * (J * 4 * 2 + (J + 1) * 3 * 2) + sizeof(float) * 3 * J * 3 + 64;
      });
}

MP_BINDINGS_ORDERED(runtime_exr, 61) {
  m.def("write_exr", [](const std::string& path, py::array_t<float, py::array::c_style | py::array::forcecast> pixels,
                        const std::vector<std::string>& channels, std::map<std::string, std::string> attributes) {
    if (pixels.ndim() != 3 || pixels.shape(2) != static_cast<py::ssize_t>(channels.size()))
      throw mp::Error(path + ": pixels must be height x width x " + std::to_string(channels.size()));
    mp::ExrImage im;
    im.height = static_cast<int>(pixels.shape(0));
    im.width = static_cast<int>(pixels.shape(1));
    im.channels = channels;
    im.pixels.assign(pixels.data(), pixels.data() + pixels.size());
    std::vector<std::pair<std::string, std::string>> attrs(attributes.begin(), attributes.end());
    py::gil_scoped_release release;
    mp::write_exr(path, im, attrs);
  }, py::arg("path"), py::arg("pixels"), py::arg("channels"), py::arg("attributes") = std::map<std::string, std::string>{},
     "Write a float32 EXR (no compression, atomically): pixels height x width x channels.");
  m.def("read_exr", [](const std::string& path) {
    mp::ExrImage im;
    {
      py::gil_scoped_release release;
      im = mp::read_exr(path);
    }
    py::array_t<float> a({im.height, im.width, static_cast<int>(im.channels.size())});
    std::copy(im.pixels.begin(), im.pixels.end(), a.mutable_data());
    return py::make_tuple(a, im.channels);
  }, py::arg("path"), "(pixels height x width x channels float32, channel names) of an EXR file.");
}
