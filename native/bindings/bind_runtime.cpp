// The crowd runtime: motionpatch._core.CrowdCore (wrapped by
// motionpatch.crowd.Crowd). Step writes into caller-owned float32 NumPy
// arrays with the GIL released; no per-frame Python.
#include <pybind11/numpy.h>
#include <map>
#include <optional>
#include <tuple>

#include <pybind11/stl.h>

#include "bindings/connect_cache.h"
#include "bindings/connect_params.h"
#include "bindings/connect_report.h"
#include "bindings/layout_arrays.h"
#include "bindings/params.h"
#include "bindings/registry.h"
#include "common/error.h"
#include "props/connect.h"
#include "runtime/prop_reach.h"
#include "runtime/crowd.h"
#include "runtime/random_walk.h"

namespace py = pybind11;

namespace {

using FloatArray = py::array_t<float, py::array::c_style>;

// Props cross as tuples (name, patch index, x, y, yaw [rad], periods,
// capacity, use_probability), resolved by python/motionpatch/crowd_layout.py.
using PropTuple = std::tuple<std::string, int, double, double, double, int, int, double>;

std::vector<mp::PropInstance> make_props(const std::vector<PropTuple>& props) {
  std::vector<mp::PropInstance> out;
  for (const auto& t : props) {
    mp::PropInstance p;
    std::tie(p.name, p.patch, p.x, p.y, p.yaw, p.periods, p.capacity, p.use_probability) = t;
    out.push_back(p);
  }
  return out;
}

// Connect parameters (props/connect.h) from a dict of the ConnectParams field
// names; an unknown key is an error. Empty dict = the defaults.
// `cache`: a props.ConnectCache or None (the connector's own).
mp::PropConnector make_connector(const py::dict& options, const py::object& cache) {
  const mp::props::ConnectParams p = mp::bindings::connect_params_from(options);
  return mp::bindings::make_prop_connector(p, mp::bindings::connect_cache_from(cache, "connect_cache"));
}

mp::Layout make_layout(py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast> types,
                       py::array_t<std::int32_t, py::array::c_style | py::array::forcecast> patches, double x0,
                       double y0, const std::vector<PropTuple>& props = {}) {
  mp::Layout l = mp::bindings::layout_from_arrays(types, patches, x0, y0);
  l.props = make_props(props);
  return l;
}

// Whether anyone can use layout prop i (runtime/prop_reach.h) into d:
// "reachable" and "reach" (the bridge counts by reason, problem, advice).
void add_reach(const mp::World& w, int i, py::dict& d) {
  const mp::PropReach r = mp::prop_reach(w, i);
  py::dict e;
  e["bridges_in"] = r.bridges_in;
  e["in_usable"] = r.in_usable;
  e["in_off_floor"] = r.in_off_floor;
  e["in_forbidden"] = r.in_forbidden;
  e["in_closed"] = r.in_closed;
  e["in_unsafe_floor"] = r.in_unsafe_floor;
  e["in_unsafe_entry"] = r.in_unsafe_entry;
  e["bridges_out"] = r.bridges_out;
  e["out_usable"] = r.out_usable;
  e["out_nowhere"] = r.out_nowhere;
  e["out_forbidden"] = r.out_forbidden;
  e["out_unsafe"] = r.out_unsafe;
  e["use_probability_zero"] = r.use_probability_zero;
  e["problem"] = r.problem;
  e["advice"] = r.advice;
  d["reachable"] = r.usable();
  d["reach"] = e;
}

py::list prop_stats_list(const mp::Crowd& c) {
  const mp::CrowdStats& s = c.stats();
  const mp::World& w = c.world();
  py::list out;
  for (int i = 0; i < w.prop_count(); ++i) {
    const mp::PropInstance& inst = w.layout().props[static_cast<size_t>(i)];
    const mp::PropUseStats& u = s.props[static_cast<size_t>(i)];
    const mp::PropSlot& sl = w.slot(w.active_slot(i));
    py::dict d;
    d["name"] = inst.name;
    d["patch"] = w.library().patches[static_cast<size_t>(inst.patch)].name;
    d["capacity"] = inst.capacity;
    d["uses"] = u.uses;
    d["patch_connections"] = u.patch_connections;
    d["crossings_forward"] = u.crossings[0];
    d["crossings_backward"] = u.crossings[1];
    d["full"] = u.full;
    d["max_inside"] = u.max_inside;
    d["inside"] = c.prop_inside(i);
    int in = 0, outb = 0;
    for (const mp::Bridge& b : sl.links.bridges) (b.into_patch ? in : outb)++;
    d["bridges_in"] = in;
    d["bridges_out"] = outb;
    d["blocked"] = static_cast<int>(sl.links.blocked_cell.size());
    d["x"] = inst.x;
    d["y"] = inst.y;
    d["connect"] = mp::bindings::connect_report_dict(sl.links.report);
    add_reach(w, i, d);
    out.append(d);
  }
  return out;
}

py::dict walk_dict(const mp::World& w, const mp::RandomWalkStats& st) {
  py::dict d;
  d["transitions"] = st.transitions;
  d["dead_ends"] = st.dead_ends;
  d["frames"] = st.frames;
  d["distinct_states"] = st.distinct_states;
  d["seconds"] = st.seconds;
  d["tile_states"] = st.tile_states;
  d["safe_floor_states"] = st.safe_floor_states;
  d["unsafe_floor_states"] = st.unsafe_floor_states;
  d["prop_states"] = st.prop_states;
  d["safe_prop_states"] = st.safe_prop_states;
  d["blocked_connections"] = st.blocked_connections;
  d["idle_bridges"] = st.idle_bridges;
  py::dict moves;
  for (int k = 0; k < 4; ++k) moves[mp::seg_kind_name(static_cast<mp::SegKind>(k))] = st.moves[k];
  d["moves"] = moves;
  py::list patches;
  const mp::Library& lib = w.library();
  for (size_t p = 0; p < lib.patches.size(); ++p) {
    py::dict e;
    e["index"] = p;
    e["name"] = lib.patches[p].name;
    e["transitions"] = st.per_patch[p];
    patches.append(e);
  }
  d["patches"] = patches;
  py::list props;
  for (int i = 0; i < w.prop_count(); ++i) {
    const mp::PropInstance& inst = w.layout().props[static_cast<size_t>(i)];
    const mp::PropSlot& sl = w.slot(w.active_slot(i));
    py::dict e;
    e["name"] = inst.name;
    e["patch"] = lib.patches[static_cast<size_t>(inst.patch)].name;
    e["parts"] = static_cast<int>(sl.links.parts.size());
    int in = 0, outb = 0;
    for (const mp::Bridge& b : sl.links.bridges) (b.into_patch ? in : outb)++;
    e["bridges_in"] = in;
    e["bridges_out"] = outb;
    e["blocked"] = static_cast<int>(sl.links.blocked_cell.size());
    e["x"] = inst.x;
    e["y"] = inst.y;
    e["connect"] = mp::bindings::connect_report_dict(sl.links.report);
    add_reach(w, i, e);
    e["uses"] = st.bridges_in[static_cast<size_t>(i)];
    e["exits"] = st.bridges_out[static_cast<size_t>(i)];
    e["patch_transitions"] = st.patch_moves[static_cast<size_t>(i)];
    e["crossings_forward"] = st.crossings_forward[static_cast<size_t>(i)];
    e["crossings_backward"] = st.crossings_backward[static_cast<size_t>(i)];
    props.append(e);
  }
  d["props"] = props;
  return d;
}

py::dict histogram_dict(const mp::Histogram& h) {
  py::dict d;
  d["count"] = h.total;
  d["mean"] = h.mean();
  d["p50"] = h.percentile(0.5);
  d["p95"] = h.percentile(0.95);
  d["p999"] = h.percentile(0.999);
  d["max"] = h.max;
  return d;
}

double ratio(double a, double b) { return b > 0 ? a / b : 0.0; }

// Step, acceleration and foot sliding per segment kind (tile, bridge,
// patch), as output and before foot locking (null while locking is off).
// Step and acceleration are over the source's p99.9; bridges and prop
// patches join the walk to the prop takes, so theirs are over the larger of
// the two sources' (measure.h joined_source; source_*_p999 say which).
py::dict kind_stats(const mp::Crowd& c, const mp::MotionStats& src) {
  const mp::CrowdStats& s = c.stats();
  const mp::JoinedSource tiles = mp::joined_source(src, src);
  const mp::JoinedSource props = mp::joined_source(src, c.prop_source_stats());
  auto one = [&](const mp::MotionStats& o, const mp::JoinedSource& ref) {
    py::dict k;
    k["junction_step"] = histogram_dict(o.step);
    k["junction_accel"] = histogram_dict(o.accel);
    k["foot_sliding"] = histogram_dict(o.slide);
    k["contact_frames"] = o.contact_frames;
    k["frames"] = o.frames;
    k["source_step_p999"] = ref.step_p999;
    k["source_accel_p999"] = ref.accel_p999;
    k["junction_step_p999_ratio"] = ratio(o.step.percentile(0.999), ref.step_p999);
    k["junction_accel_p999_ratio"] = ratio(o.accel.percentile(0.999), ref.accel_p999);
    k["foot_sliding_ratio"] = ratio(o.slide.mean(), src.slide.mean());
    return k;
  };
  const bool locking = c.synthesis_foot_lock().enabled;
  py::dict out;
  const char* names[mp::kMotionKinds] = {"tiles", "bridges", "patches", "transitions"};
  for (int i = 0; i < mp::kMotionKinds; ++i) {
    const mp::JoinedSource& ref = i == mp::kBridgeKind || i == mp::kPatchKind ? props : tiles;
    py::dict k;
    k["output"] = one(s.output_kind[i], ref);
    k["unlocked"] = locking ? py::object(one(s.unlocked_kind[i], ref)) : py::object(py::none());
    out[names[i]] = k;
  }
  py::dict all;
  all["output"] = one(s.output, tiles);
  all["unlocked"] = locking ? py::object(one(s.unlocked, tiles)) : py::object(py::none());
  out["all"] = all;
  return out;
}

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
  d["prop_block_escapes"] = s.prop_block_escapes;
  d["avoidance_radius"] = c.params().avoidance_radius;
  d["encounter_radius"] = c.params().encounter_radius;
  d["avoidance_failures"] = s.avoidance_failures;
  d["decisions_on_threads"] = s.decisions_on_threads;
  d["decisions_redone"] = s.decisions_redone;
  d["close_encounters"] = s.close_encounters;
  d["close_pair_frames"] = s.close_pair_frames;
  d["min_distance"] = s.min_distance < 1e8 ? py::object(py::float_(s.min_distance)) : py::object(py::none());
  d["forbidden_entries"] = s.forbidden_entries;
  d["forbidden_character_frames"] = s.forbidden_character_frames;
  d["junctions"] = s.junctions;
  d["jumps"] = s.jumps;
  d["goal_reached"] = s.goal_reached;
  d["repaints"] = s.repaints;
  d["segment_turns"] = s.segment_turns;
  d["capacity_exceeded"] = s.capacity_exceeded;
  d["prop_moves"] = s.prop_moves;
  {
    py::dict seg;
    for (int k = 0; k < 4; ++k) seg[mp::seg_kind_name(static_cast<mp::SegKind>(k))] = s.segments[k];
    d["segments"] = seg;
  }
  d["props"] = prop_stats_list(c);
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
    {
      // The same measures over the frames played in bridges and prop patches only.
      const mp::MotionStats& o = s.output_props;
      py::dict pm;
      pm["junction_step"] = histogram_dict(o.step);
      pm["junction_accel"] = histogram_dict(o.accel);
      pm["foot_sliding"] = histogram_dict(o.slide);
      pm["junction_step_p95_ratio"] = ratio(o.step.percentile(0.95), src.step.percentile(0.95));
      pm["junction_accel_p95_ratio"] = ratio(o.accel.percentile(0.95), src.accel.percentile(0.95));
      pm["foot_sliding_ratio"] = ratio(o.slide.mean(), src.slide.mean());
      pm["contact_frames"] = o.contact_frames;
      m["props"] = pm;
    }
    m["kinds"] = kind_stats(c, src);
    m["foot_lock"] = c.synthesis_foot_lock().enabled;
    m["locked_leg_frames"] = s.locked_leg_frames;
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

// {style: weight} in order (a dict, or (style, weight) pairs).
std::vector<mp::StyleWeight> style_weights(py::handle v) {
  std::vector<mp::StyleWeight> out;
  if (v.is_none()) return out;
  const py::object items = py::isinstance<py::dict>(v) ? py::reinterpret_borrow<py::dict>(v).attr("items")()
                                                       : py::reinterpret_borrow<py::object>(v);
  try {
    for (py::handle it : items) {
      const py::tuple kv = py::reinterpret_borrow<py::object>(it).cast<py::tuple>();
      if (kv.size() != 2) throw py::cast_error();
      out.push_back({kv[0].cast<std::string>(), kv[1].cast<double>()});
    }
  } catch (const py::cast_error&) {
    throw mp::Error("style_weights must map style names to numbers, e.g. {'feminine': 1, 'masculine': 2}");
  }
  return out;
}

// CrowdParams from keywords, by their field names (measure_params' two
// directly: contact_height, contact_speed).
const mp::bindings::Params<mp::CrowdParams>& crowd_params() {
  using C = mp::CrowdParams;
  using P = mp::bindings::Params<C>;
  static const P p = [] {
    P q("crowd parameters");
    q.field("characters", &C::characters).field("seed", &C::seed).field("avoidance_radius", &C::avoidance_radius)
        .field("encounter_radius", &C::encounter_radius)
        .custom("behaviour", [](C& c, py::handle v, const std::string& what) {
          const std::string b = P::value<std::string>(v, what, "behaviour");
          if (b == "wander") c.behaviour = mp::Behaviour::Wander;
          else if (b == "goal") c.behaviour = mp::Behaviour::Goal;
          else throw mp::Error("behaviour must be 'wander' or 'goal', not '" + b + "'");
        })
        .field("goal_cell", &C::goal_cell).field("spawn_cells", &C::spawn_cells).field("goal_detour", &C::goal_detour)
        .field("avoid_stride", &C::avoid_stride).field("avoid_horizon", &C::avoid_horizon)
        .field("blend_halflife", &C::blend_halflife).field("measure", &C::measure).field("threads", &C::threads)
        .field("stay_seconds", &C::stay_seconds).field("prop_attraction", &C::prop_attraction)
        .field("contact_height", &C::measure_params, &mp::MeasureParams::contact_height)
        .field("contact_speed", &C::measure_params, &mp::MeasureParams::contact_speed)
        .field("foot_lock", &C::foot_lock, &mp::FootLockParams::enabled)
        .field("foot_lock_release", &C::foot_lock, &mp::FootLockParams::release)
        .field("foot_lock_start_speed", &C::foot_lock, &mp::FootLockParams::start_speed)
        .field("segment_turns", &C::segment_turns)
        .field("segment_turn_position_tolerance", &C::segment_turn_params, &mp::SegmentTurnParams::position_tolerance)
        .field("segment_turn_heading_tolerance", &C::segment_turn_params, &mp::SegmentTurnParams::heading_tolerance)
        .field("segment_turn_threshold", &C::segment_turn_params, &mp::SegmentTurnParams::threshold)
        .field("segment_turn_stride", &C::segment_turn_params, &mp::SegmentTurnParams::stride)
        .field("segment_turn_min_tail", &C::segment_turn_params, &mp::SegmentTurnParams::min_tail)
        .custom("style_weights", [](C& c, py::handle v, const std::string&) { c.style_weights = style_weights(v); });
    return q;
  }();
  return p;
}

}  // namespace

MP_BINDINGS_ORDERED(runtime, 60) {
  py::class_<mp::Crowd>(m, "CrowdCore", "The native crowd (use motionpatch.Crowd).")
      .def(py::init([](const mp::Library& lib, py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast> types,
                       py::array_t<std::int32_t, py::array::c_style | py::array::forcecast> patches, double x0, double y0,
                       const std::vector<PropTuple>& props, const py::dict& connect, const py::object& connect_cache,
                       const py::kwargs& kw) {
             const mp::CrowdParams p = crowd_params().read(kw);
             mp::Layout layout = make_layout(types, patches, x0, y0, props);
             mp::PropConnector con = make_connector(connect, connect_cache);
             py::gil_scoped_release release;
             return std::make_unique<mp::Crowd>(lib, layout, p, con);
           }),
           py::keep_alive<1, 2>(), py::arg("library"), py::arg("types"), py::arg("patches"), py::arg("x0"),
           py::arg("y0"), py::arg("props") = std::vector<PropTuple>{}, py::arg("connect") = py::dict(),
           py::arg("connect_cache") = py::none(),
           "connect_cache: a props.ConnectCache shared between crowds (or None). Keywords: the fields of CrowdParams (native/runtime/crowd.h: characters, seed, avoidance_radius, "
           "encounter_radius, behaviour 'wander' or 'goal', goal_cell, spawn_cells, goal_detour, avoid_stride, "
           "avoid_horizon, blend_halflife, measure, threads, stay_seconds, prop_attraction, contact_height, "
           "contact_speed, foot_lock, foot_lock_release, foot_lock_start_speed, segment_turns, segment_turn_position_tolerance, segment_turn_heading_tolerance, segment_turn_threshold, segment_turn_stride, segment_turn_min_tail, style_weights {style: weight}); unset ones keep the C++ defaults.")
      .def_property_readonly("characters", &mp::Crowd::characters)
      .def_property_readonly("joints", &mp::Crowd::joints)
      .def_property_readonly("fps", &mp::Crowd::fps)
      .def_property_readonly("frame", &mp::Crowd::frame)
      .def("step", [](mp::Crowd& c, int frames, py::object rotations, py::object roots,
                      std::optional<std::vector<std::int32_t>> poses_for) {
        // poses_for: the characters posed (rows of the arrays in that order); None = everybody.
        float* r = nullptr;
        float* p = nullptr;
        const int rows = poses_for ? static_cast<int>(poses_for->size()) : c.characters();
        check_out(rotations, "rotations", {rows, frames, c.joints(), 4}, r);
        check_out(roots, "root_positions", {rows, frames, 3}, p);
        py::gil_scoped_release release;
        c.step(frames, r, p, poses_for ? &*poses_for : nullptr);
      }, py::arg("frames"), py::arg("rotations") = py::none(), py::arg("root_positions") = py::none(),
         py::arg("poses_for") = py::none())
      .def("repaint", [](mp::Crowd& c, int i, int j, const std::string& type, int patch) {
        c.repaint(i, j, mp::parse_cell_type(type, "repaint"), patch);
      }, py::arg("i"), py::arg("j"), py::arg("cell_type"), py::arg("patch") = -1)
      .def("set_goal", &mp::Crowd::set_goal)
      .def("move_prop", [](mp::Crowd& c, int i, double x, double y, double yaw) {
        py::gil_scoped_release release;
        c.move_prop(i, x, y, yaw);
      }, py::arg("index"), py::arg("x"), py::arg("y"), py::arg("yaw"))
      .def("prop_stats", &prop_stats_list)
      .def("prop_parts", [](const mp::Crowd& c) {
        // per layout prop: its placed parts (patch name, x, y, yaw of the patch frame origin, size x, size y)
        const mp::World& w = c.world();
        py::list out;
        for (int i = 0; i < w.prop_count(); ++i) {
          py::list parts;
          for (const mp::PlacedPart& pp : w.slot(w.active_slot(i)).links.parts) {
            const mp::Patch& p = w.library().patches[static_cast<size_t>(pp.patch)];
            parts.append(py::make_tuple(p.name, pp.x, pp.y, pp.yaw, p.size_x, p.size_y));
          }
          out.append(parts);
        }
        return out;
      })
      .def("segment_kinds", [](const mp::Crowd& c) {
        // per character: 0 tile, 1 bridge in, 2 patch connection, 3 bridge out
        py::array_t<std::int32_t> a(c.characters());
        for (int k = 0; k < c.characters(); ++k) a.mutable_data()[k] = static_cast<int>(c.character_segment_kind(k));
        return a;
      })
      .def("foot_contacts", [](const mp::Crowd& c) {
        // The foot lock's legs (hip, knee, ankle joints) and contacts per library frame (frames x legs):
        // "contact" 1 = the ankle planted, "toe_contact" 1 = only the toe planted (heel off).
        const mp::FootLockSetup& fl = c.synthesis_foot_lock();
        py::list legs;
        for (const mp::Leg& l : fl.legs) legs.append(py::make_tuple(l.hip, l.knee, l.ankle));
        const py::ssize_t L = static_cast<py::ssize_t>(fl.legs.size());
        const py::ssize_t F = L ? static_cast<py::ssize_t>(fl.contact.size()) / L : 0;
        py::array_t<std::uint8_t> a({F, L}), t({F, L});
        for (size_t i = 0; i < fl.contact.size(); ++i) {
          a.mutable_data()[i] = fl.contact[i] == mp::FootLockSetup::kAnkle;
          t.mutable_data()[i] = fl.contact[i] == mp::FootLockSetup::kToe;
        }
        py::dict d;
        d["legs"] = legs;
        d["contact"] = a;
        d["toe_contact"] = t;
        return d;
      })
      .def("played_frames", [](const mp::Crowd& c) {
        // per character: library motion frame played at the last output frame (-2 before any)
        py::array_t<std::int32_t> a(c.characters());
        for (int k = 0; k < c.characters(); ++k) a.mutable_data()[k] = c.played_frame(k);
        return a;
      })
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
      .def_property_readonly("bytes_per_character", &mp::Crowd::bytes_per_character,
                             "Planning and synthesis state per character [bytes] (not the output arrays).")
      .def_property_readonly(
          "world_table_bytes", [](const mp::Crowd& c) { return c.world().table_bytes(); },
          "Bytes of the planning tables of the crowd's layout (per cell, per distinct safety row, per state where kept).");
}

// Walking styles (docs/runtime.md, Styles): the library's, and each character's.
MP_BINDINGS_ORDERED(runtime_styles, 61) {
  m.def("library_styles", &mp::library_styles, py::arg("library"),
        "Walking styles of the library's floor tiles, in patch order: tiles sharing a motion type are its styles; "
        "'TYPE-STYLE' is style STYLE, a tile named as its type is 'default' (docs/runtime.md, Styles).");
  m.def("tile_style", &mp::tile_style, py::arg("patch"), "Style of a floor tile ('' for other patches).");
  auto crowd = py::reinterpret_borrow<py::class_<mp::Crowd>>(m.attr("CrowdCore"));
  crowd.def("character_styles", [](const mp::Crowd& c) {
    // per character: index into style_names of its style (0 without style weights)
    py::array_t<std::int32_t> a(c.characters());
    for (int k = 0; k < c.characters(); ++k) a.mutable_data()[k] = c.character_style(k);
    return a;
  });
  crowd.def("character_patches", [](const mp::Crowd& c) {
    // per character: library patch its current segment plays (-1 on a bridge)
    py::array_t<std::int32_t> a(c.characters());
    for (int k = 0; k < c.characters(); ++k) a.mutable_data()[k] = c.character_patch(k);
    return a;
  });
  crowd.def("style_props", [](const mp::Crowd& c) {
    // per style weight: how its characters meet the layout's props (docs/runtime.md, Styles and props)
    py::dict out;
    for (size_t i = 0; i < c.params().style_weights.size(); ++i) {
      const mp::World& w = c.style_world(static_cast<int>(i));
      py::dict d;
      d["props"] = w.prop_count() == 0 ? "none" : &w == &c.world() ? "joined" : "obstacles";
      d["blocked_connections"] = w.blocked_connections();
      out[py::str(c.params().style_weights[i].style)] = d;
    }
    return out;
  });
  crowd.def_property_readonly("style_names", [](const mp::Crowd& c) {
    std::vector<std::string> out;
    for (const mp::StyleWeight& w : c.params().style_weights) out.push_back(w.style);
    return out;
  });
}

MP_BINDINGS_ORDERED(runtime_walk, 62) {
  m.def("prop_patch_indices", &mp::prop_patch_indices, py::arg("library"),
        "Patch indices a layout prop may name (Prop patches and rows' lower ends: lower end, middle, upper end "
        "consecutive), ascending.");
  m.def("layout_random_walk", [](const mp::Library& lib, py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast> types,
                                 py::array_t<std::int32_t, py::array::c_style | py::array::forcecast> patches, double x0,
                                 double y0, const std::vector<PropTuple>& props, std::int64_t transitions, std::uint64_t seed,
                                 const py::dict& connect, const py::object& connect_cache) {
    mp::Layout layout = make_layout(types, patches, x0, y0, props);
    mp::PropConnector con = make_connector(connect, connect_cache);
    py::gil_scoped_release release;
    mp::World world(lib, layout, con);
    mp::RandomWalkStats st = mp::random_walk(world, transitions, seed);
    py::gil_scoped_acquire acquire;
    return walk_dict(world, st);
  }, py::arg("library"), py::arg("types"), py::arg("patches"), py::arg("x0"), py::arg("y0"), py::arg("props"),
     py::arg("transitions"), py::arg("seed") = 1, py::arg("connect") = py::dict(),
     py::arg("connect_cache") = py::none(),
     "Random walk over a layout's graph (tiles, bridges, prop patches) without synthesis: counts per patch and prop.");
}
