// Prop patches (native/props): boxes, box suggestions, building prop and
// extensible patches, foot checks and joining a placed prop to the tiled floor.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "bindings/connect_cache.h"
#include "bindings/connect_params.h"
#include "bindings/connect_report.h"
#include "bindings/layout_arrays.h"
#include "bindings/params.h"
#include "bindings/registry.h"
#include "common/error.h"
#include "props/body_tracks.h"
#include "props/box_suggest.h"
#include "props/prop_box.h"
#include "props/prop_patch.h"
#include "props/extensible_row.h"
#include "props/connect.h"

namespace py = pybind11;
namespace pp = mp::props;

namespace {

template <typename T>
py::array_t<T> to_array(const std::vector<T>& v, std::vector<py::ssize_t> shape) {
  py::array_t<T> a(shape);
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

pp::PropParams prop_params(const py::dict& kw) {
  using P = pp::PropParams;
  static const mp::bindings::Params<P> params = [] {
    mp::bindings::Params<P> q("prop parameters");
    q.field("name", &P::name).field("motion_type", &P::motion_type).field("margin", &P::margin)
        .field("min_inside_frames", &P::min_inside_frames).field("merge_distance", &P::merge_distance)
        .field("merge_heading", &P::merge_heading).field("merge_pose", &P::merge_pose)
        .field("contact_band", &P::contact_band).field("footprint_margin", &P::footprint_margin)
        .field("similarity_threshold", &P::similarity, &mp::SimilarityParams::threshold);
    return q;
  }();
  return params.read(kw);
}

py::dict report_dict(const mp::Database& db, const pp::PropBuildReport& r) {
  py::dict d;
  d["crossings"] = r.crossings;
  d["stays"] = r.stays;
  d["merged_entries"] = r.merged_entries;
  d["merged_exits"] = r.merged_exits;
  py::list removed;
  for (const auto& x : r.removed) {
    const auto& t = db.takes[static_cast<size_t>(x.take)];
    removed.append(py::make_tuple(t.source, x.first - t.first_frame, x.last - t.first_frame, x.reason));
  }
  d["removed"] = removed;
  d["json"] = r.json;
  return d;
}

// [(take, PropBox[, solids])], solids as 6-sequences in the box frame.
std::vector<pp::PropSource> sources_from(const py::sequence& sources) {
  std::vector<pp::PropSource> out;
  for (size_t i = 0; i < sources.size(); ++i) {
    const py::sequence t = sources[i].cast<py::sequence>();
    if (t.size() < 2 || t.size() > 3)
      throw mp::Error("prop sources[" + std::to_string(i) + "] must be (take, box) or (take, box, solids)");
    pp::PropSource s{t[0].cast<int>(), t[1].cast<pp::PropBox>(), {}};
    if (t.size() == 3 && !t[2].is_none())
      for (const auto& v : t[2].cast<std::vector<std::vector<float>>>()) {
        if (v.size() != 6)
          throw mp::Error("prop sources[" + std::to_string(i) + "]: a solid is (min x, min y, min z, max x, max y, max z)");
        s.solids.push_back({v[0], v[1], v[2], v[3], v[4], v[5]});
      }
    out.push_back(s);
  }
  return out;
}

pp::ConnectParams connect_params(const py::kwargs& kw) { return mp::bindings::connect_params_from(kw); }

mp::Layout layout_from_arrays(py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast> types,
                              py::array_t<std::int32_t, py::array::c_style | py::array::forcecast> patches,
                              std::pair<double, double> origin) {
  return mp::bindings::layout_from_arrays(types, patches, origin.first, origin.second);
}

// (name, patch, x, y, yaw [, periods [, capacity [, use_probability]]]).
mp::PropInstance instance_from_tuple(const py::sequence& t) {
  if (t.size() < 5 || t.size() > 8)
    throw mp::Error("prop instance must be (name, patch, x, y, yaw[, periods[, capacity[, use_probability]]])");
  mp::PropInstance p;
  p.name = t[0].cast<std::string>();
  p.patch = t[1].cast<int>();
  p.x = t[2].cast<double>();
  p.y = t[3].cast<double>();
  p.yaw = t[4].cast<double>();
  if (t.size() > 5) p.periods = t[5].cast<int>();
  if (t.size() > 6) p.capacity = t[6].cast<int>();
  if (t.size() > 7) p.use_probability = t[7].cast<double>();
  return p;
}

py::dict links_dict(const mp::PropLinks& L) {
  py::dict d;
  const auto P = static_cast<py::ssize_t>(L.parts.size());
  py::array_t<std::int32_t> part_patch(P);
  py::array_t<double> part_pose({P, py::ssize_t{3}});
  for (py::ssize_t i = 0; i < P; ++i) {
    const mp::PlacedPart& q = L.parts[static_cast<size_t>(i)];
    part_patch.mutable_at(i) = q.patch;
    part_pose.mutable_at(i, 0) = q.x;
    part_pose.mutable_at(i, 1) = q.y;
    part_pose.mutable_at(i, 2) = q.yaw;
  }
  d["part_patch"] = part_patch;
  d["part_pose"] = part_pose;
  const auto B = static_cast<py::ssize_t>(L.bridges.size());
  size_t N = 0;
  for (const auto& b : L.bridges) N += b.samples.size();
  py::array_t<bool> into(B);
  py::array_t<std::int32_t> cell(B), conn(B), entry(B), part(B), portal(B), offsets(B + 1);
  py::array_t<float> edit({B, py::ssize_t{3}}), pose(B), jump_pose(B);
  py::array_t<std::int32_t> via({B, py::ssize_t{4}});  // jump, via_cell, via_conn, via_first
  py::array_t<std::int32_t> frame(static_cast<py::ssize_t>(N));
  py::array_t<float> samples({static_cast<py::ssize_t>(N), py::ssize_t{3}});
  bool* into_p = into.mutable_data();
  std::int32_t *cell_p = cell.mutable_data(), *conn_p = conn.mutable_data(), *entry_p = entry.mutable_data(),
               *part_p = part.mutable_data(), *portal_p = portal.mutable_data(), *off_p = offsets.mutable_data(),
               *frame_p = frame.mutable_data();
  float *edit_p = edit.mutable_data(), *pose_p = pose.mutable_data(), *sample_p = samples.mutable_data();
  size_t n = 0;
  off_p[0] = 0;
  for (size_t i = 0; i < static_cast<size_t>(B); ++i) {
    const mp::Bridge& b = L.bridges[i];
    into_p[i] = b.into_patch;
    cell_p[i] = b.cell;
    conn_p[i] = b.tile_conn;
    entry_p[i] = b.tile_entry;
    part_p[i] = b.part;
    portal_p[i] = b.portal;
    edit_p[3 * i] = b.edit_dx;
    edit_p[3 * i + 1] = b.edit_dy;
    edit_p[3 * i + 2] = b.edit_dyaw;
    pose_p[i] = b.pose_distance;
    jump_pose.mutable_data()[i] = b.jump_pose_distance;
    std::int32_t* v = via.mutable_data() + 4 * i;
    v[0] = b.jump;
    v[1] = b.via_cell;
    v[2] = b.via_conn;
    v[3] = b.via_first;
    for (const mp::RootSample& r : b.samples) {
      frame_p[n] = r.frame;
      sample_p[3 * n] = r.x;
      sample_p[3 * n + 1] = r.y;
      sample_p[3 * n + 2] = r.yaw;
      ++n;
    }
    off_p[i + 1] = static_cast<std::int32_t>(n);
  }
  d["bridge_into"] = into;
  d["bridge_cell"] = cell;
  d["bridge_tile_conn"] = conn;
  d["bridge_tile_entry"] = entry;
  d["bridge_part"] = part;
  d["bridge_portal"] = portal;
  d["bridge_edit"] = edit;
  d["bridge_pose_distance"] = pose;
  d["bridge_via"] = via;
  d["bridge_jump_pose_distance"] = jump_pose;
  d["bridge_offsets"] = offsets;
  d["sample_frame"] = frame;
  d["sample_pose"] = samples;
  const auto M = static_cast<py::ssize_t>(L.blocked_cell.size());
  py::array_t<std::int32_t> blocked({M, py::ssize_t{2}});
  for (py::ssize_t i = 0; i < M; ++i) {
    blocked.mutable_at(i, 0) = L.blocked_cell[static_cast<size_t>(i)];
    blocked.mutable_at(i, 1) = L.blocked_conn[static_cast<size_t>(i)];
  }
  d["blocked"] = blocked;
  d["report"] = mp::bindings::connect_report_dict(L.report);
  return d;
}

// The artist's box and its text form.
void bind_prop_box(py::module_& m_props) {
  py::class_<pp::PropBox>(m_props, "PropBox")
      .def(py::init([](double cx, double cy, double cz, double sx, double sy, double sz, double yaw) {
             pp::PropBox b{cx, cy, cz, sx, sy, sz, yaw};
             b.validate();
             return b;
           }),
           py::arg("cx"), py::arg("cy"), py::arg("cz"), py::arg("sx"), py::arg("sy"), py::arg("sz"),
           py::arg("yaw") = 0.0, "Centre [m], size [m] and yaw [rad] in the take's ground frame (Z up).")
      .def_readwrite("cx", &pp::PropBox::cx)
      .def_readwrite("cy", &pp::PropBox::cy)
      .def_readwrite("cz", &pp::PropBox::cz)
      .def_readwrite("sx", &pp::PropBox::sx)
      .def_readwrite("sy", &pp::PropBox::sy)
      .def_readwrite("sz", &pp::PropBox::sz)
      .def_readwrite("yaw", &pp::PropBox::yaw)
      .def("validate", &pp::PropBox::validate, py::arg("what") = "box")
      .def("to_box", [](const pp::PropBox& b, double x, double y) {
        auto g = pp::to_box(b, x, y);
        return py::make_tuple(g.x, g.y);
      })
      .def("from_box", [](const pp::PropBox& b, double x, double y) {
        auto g = pp::from_box(b, x, y);
        return py::make_tuple(g.x, g.y);
      })
      .def("__repr__", [](const pp::PropBox& b) { return "PropBox(" + pp::format_box(b) + ")"; })
      .def("format", &pp::format_box, "CX,CY,CZ,SX,SY,SZ,YAW_DEGREES");
  m_props.def("parse_box", &pp::parse_box, py::arg("text"));
}

// What a take's motion says: the joint that carries it, its body tracks.
void bind_body_tracks(py::module_& m_props) {
  m_props.def("locomotion_joint", &pp::locomotion_joint, py::arg("skeleton"));
  m_props.def("body_tracks", [](const mp::Database& db) {
    pp::BodyTracks t;
    {
      py::gil_scoped_release release;
      t = pp::body_tracks(db);
    }
    py::dict d;
    const py::ssize_t F = t.frames;
    d["pelvis"] = t.pelvis;
    d["foot_joints"] = py::make_tuple(t.foot_joints[0], t.foot_joints[1]);
    d["pelvis_pos"] = to_array(t.pelvis_pos, {F, 3});
    d["facing"] = to_array(t.facing, {F});
    d["travel"] = to_array(t.travel, {F});
    d["speed"] = to_array(t.speed, {F});
    d["foot_low"] = to_array(t.foot_low, {F, 2, 3});
    d["still"] = to_array(t.still, {F, 2});
    d["take_of"] = to_array(t.take_of, {F});
    return d;
  }, py::arg("database"), "Per-frame pelvis path, headings and feet (dict of NumPy arrays).");
}

// One prop patch from boxed takes, and the box a take suggests.
void bind_prop_patch(py::module_& m_props) {
  m_props.def("build_prop_patch", [](const mp::Database& db, const py::sequence& sources, const py::kwargs& kw) {
    const std::vector<pp::PropSource> src = sources_from(sources);
    const pp::PropParams p = prop_params(kw);
    pp::PropBuild b;
    {
      py::gil_scoped_release release;
      b = pp::build_prop_patch(db, src, p);
    }
    return py::make_tuple(b.library, report_dict(db, b.report));
  }, py::arg("database"), py::arg("sources"),
     "Build one prop patch from [(take index, PropBox[, solids])] (solids: [(min x, min y, min z, max x, max y, "
     "max z)] in the box frame, e.g. a suggestion's; none = the box is the solid); returns (Library, report dict). Parameters as keywords "
     "(name, motion_type, min_inside_frames, merge_distance, merge_heading, merge_pose, contact_band, "
     "footprint_margin, similarity_threshold).");

  m_props.def("suggest_box", [](const mp::Database& db, int take, const std::string& kind) {
    pp::SuggestParams p;
    p.kind = kind;
    pp::BoxSuggestion s;
    {
      py::gil_scoped_release release;
      s = pp::suggest_box(db, take, p);
    }
    py::dict d;
    d["kind"] = s.kind;
    d["box"] = s.box;
    d["floor_z"] = s.floor_z;
    d["notes"] = s.notes;
    py::list solids;
    for (const mp::Patch::Solid& b : s.solids) solids.append(py::make_tuple(b.min_x, b.min_y, b.min_z, b.max_x, b.max_y, b.max_z));
    d["solids"] = solids;
    d["levels"] = s.levels;
    d["worst_depth"] = s.worst_depth;
    py::list ev;
    for (const auto& e : s.evidence) {
      py::dict x;
      x["what"] = e.what;
      x["first"] = e.first;
      x["last"] = e.last;
      x["x"] = e.x;
      x["y"] = e.y;
      x["height"] = e.height;
      ev.append(x);
    }
    d["evidence"] = ev;
    return d;
  }, py::arg("database"), py::arg("take") = 0, py::arg("kind") = "auto",
     "A proposed box from the motion with its evidence (dict); for the artist to check, never used silently.");
}

// A row of obstacles (lower end, middle, upper end) and its check.
void bind_extensible_row(py::module_& m_props) {
  m_props.def("build_extensible_row", [](const mp::Database& db, const std::vector<std::pair<int, pp::PropBox>>& sources,
                                         double spacing, double width, int start_window, double max_position_edit,
                                         double max_heading_edit, double pose_threshold, double over_tolerance,
                                         const py::kwargs& kw) {
    std::vector<pp::PropSource> src;
    for (const auto& [take, box] : sources) src.push_back({take, box, {}});
    pp::RowParams p;
    p.prop = prop_params(kw);
    p.spacing = spacing;
    p.width = width;
    p.start_window = start_window;
    p.pose_threshold = pose_threshold;
    p.over_tolerance = over_tolerance;
    p.edit.max_position_edit = max_position_edit;
    p.edit.max_heading_edit = max_heading_edit;
    pp::RowBuild b;
    {
      py::gil_scoped_release release;
      b = pp::build_extensible_row(db, src, p);
    }
    py::dict d;
    d["through"] = py::make_tuple(b.report.through[0], b.report.through[1]);
    d["searched_starts"] = b.report.searched_starts;
    d["found_connections"] = b.report.found_connections;
    d["pruned_pairs"] = py::make_tuple(b.report.pruned_pairs[0], b.report.pruned_pairs[1]);
    d["period_measured"] = b.report.period_measured;
    py::list removed;
    for (const auto& x : b.report.removed) {
      const auto& t = db.takes[static_cast<size_t>(x.take)];
      removed.append(py::make_tuple(t.source, x.first - t.first_frame, x.last - t.first_frame, x.reason));
    }
    d["removed"] = removed;
    d["json"] = b.report.json;
    return py::make_tuple(b.library, d);
  }, py::arg("database"), py::arg("sources"), py::arg("spacing") = 2.0, py::arg("width") = 1.2,
     py::arg("start_window") = 12, py::arg("max_position_edit") = 0.15, py::arg("max_heading_edit") = 0.35,
     py::arg("pose_threshold") = 0.5, py::arg("over_tolerance") = 0.12,
     "Lower end, middle and upper end of a row of obstacles; returns (Library with 3 patches, report dict).");
  m_props.def("check_row", [](const mp::Library& lib, int k) {
    const pp::RowCheck c = pp::check_row(lib, k);
    py::dict d;
    d["dead_end_free"] = c.dead_end_free;
    d["crosses_forward"] = c.crosses_forward;
    d["crosses_backward"] = c.crosses_backward;
    d["nodes"] = c.nodes;
    d["edges"] = c.edges;
    d["problem"] = c.problem;
    return d;
  }, py::arg("library"), py::arg("k"));
}

// Joining a placed prop to the tiled floor, the cache kept between calls and
// the cells' open sides it goes by.
void bind_prop_connect(py::module_& m_props) {
  m_props.def("connect_prop", [](const mp::Library& lib,
                                 py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast> types,
                                 py::array_t<std::int32_t, py::array::c_style | py::array::forcecast> patches,
                                 std::pair<double, double> origin, const py::sequence& instance, const py::kwargs& kw) {
    const mp::Layout layout = layout_from_arrays(types, patches, origin);
    const mp::PropInstance inst = instance_from_tuple(instance);
    py::dict options;
    std::shared_ptr<mp::bindings::SharedConnectCache> cache;
    for (auto item : kw) {
      if (py::str(item.first).cast<std::string>() == "cache") {
        cache = mp::bindings::connect_cache_from(item.second, "connect_prop: cache");
      } else {
        options[item.first] = item.second;
      }
    }
    const pp::ConnectParams p = connect_params(options);
    const mp::PropConnector connect = mp::bindings::make_prop_connector(p, cache);
    mp::PropLinks links;
    {
      py::gil_scoped_release release;
      links = connect(lib, layout, inst);
    }
    return links_dict(links);
  }, py::arg("library"), py::arg("cell_types"), py::arg("cell_patches"), py::arg("origin"), py::arg("instance"),
     "Join a placed prop to the tiled floor (native/props/connect.h). cell_types / cell_patches: height x width "
     "(0 empty, 1 walkable, 2 forbidden; tile patch index), origin: (x0, y0) of cell (0, 0); instance: (name, patch, "
     "x, y, yaw[, periods[, capacity[, use_probability]]]). Parameters as keywords (max_position_edit, "
     "position_edit_per_metre, max_heading_edit, heading_edit_per_metre, pose_metric (rotations | positions), "
     "pose_threshold, joint_weights, clearance, joint_clearance, min_length, widen_steps, widen_pose_factor, "
     "widen_edit_factor, max_bridges_per_portal, motion_search_below, motion_candidates, motion_search_length, threads) and cache (a ConnectCache kept between calls; default: a new one). Returns a dict of NumPy arrays: part_patch (P), part_pose (P x 3: x, y, "
     "yaw of each part's patch frame origin), bridge_* (B: into, cell, tile_conn, tile_entry, part, portal, edit B x 3, "
     "pose_distance, via B x 4: jump, via_cell, via_conn, via_first (jump -1: one cut), jump_pose_distance, "
     "offsets B + 1 into the samples), sample_frame (N), sample_pose (N x 3 world x, y, yaw), "
     "blocked (M x 2: cell, connection); and report (dict: thresholds used per direction 'into' / 'out', per-portal "
     "'portals' with closest_pose, 'problem' and 'advice' in words, empty when bridges lead in and out).");
  py::class_<mp::bindings::SharedConnectCache, std::shared_ptr<mp::bindings::SharedConnectCache>>(
      m_props, "ConnectCache",
      "What connect_prop keeps between calls (native/props/connect_cache.h: floor tile indexes, the library's joint "
      "positions); owned by the caller, passed as cache= / connect_cache=.")
      .def(py::init<>())
      .def("clear", [](mp::bindings::SharedConnectCache& c) {
        std::lock_guard<std::mutex> hold(c.lock);
        c.cache.clear();
      }, "Forget everything (after editing a tile's samples or the motion in place).")
      .def_property_readonly("bytes", [](mp::bindings::SharedConnectCache& c) {
        std::lock_guard<std::mutex> hold(c.lock);
        return c.cache.bytes();
      })
      .def_property_readonly("tiles", [](mp::bindings::SharedConnectCache& c) {
        std::lock_guard<std::mutex> hold(c.lock);
        return c.cache.tile_count();
      });
  m_props.def("cell_masks", [](py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast> types,
                               py::array_t<std::int32_t, py::array::c_style | py::array::forcecast> patches) {
    const mp::Layout layout = layout_from_arrays(types, patches, {0.0, 0.0});
    return pp::cell_masks(layout);
  }, py::arg("cell_types"), py::arg("cell_patches"), "Open-side mask of every cell (World's rule), row by row.");
}

}  // namespace

MP_BINDINGS(props) {
  auto m_props = m.def_submodule("props", "prop patches (native/props)");
  bind_prop_box(m_props);
  bind_body_tracks(m_props);
  bind_prop_patch(m_props);
  bind_extensible_row(m_props);
  bind_prop_connect(m_props);
}
