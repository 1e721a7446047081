// Retargeting: humanoid role maps as {role: joint name(s)} dicts, the
// retarget call, skeleton construction (for Blender armatures), floors and
// foot contacts.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cmath>

#include "bindings/registry.h"
#include "common/error.h"
#include "retarget/retarget.h"

namespace py = pybind11;

namespace {

std::string limb_key(int side, int role) { return std::string(mp::side_name(side)) + "_" + mp::limb_role_name(role); }

py::dict roles_to_dict(const mp::Skeleton& s, const mp::HumanoidMap& m) {
  py::dict d;
  auto name = [&](int j) -> py::object {
    if (j < 0) return py::none();
    return py::str(s.joints[j].name);
  };
  auto names = [&](const std::vector<int>& js) {
    py::list l;
    for (int j : js) l.append(s.joints[j].name);
    return l;
  };
  d["pelvis"] = name(m.pelvis);
  d["spine"] = names(m.spine);
  d["chest"] = name(m.chest);
  d["neck"] = names(m.neck);
  d["head"] = name(m.head);
  for (int side : {mp::Left, mp::Right}) {
    for (int role = 0; role < mp::kLimbRoleCount; ++role) d[py::str(limb_key(side, role))] = name(m.limb[side][role]);
  }
  return d;
}

// Role dict -> HumanoidMap; every unknown role and every name missing from
// the skeleton is listed in one error.
mp::HumanoidMap roles_from_dict(const mp::Skeleton& s, const py::dict& d, const std::string& which) {
  mp::HumanoidMap m;
  std::vector<std::string> missing, unknown;
  auto index = [&](const py::handle& v) -> int {
    if (v.is_none()) return -1;
    const std::string n = v.cast<std::string>();
    const int j = s.find(n);
    if (j < 0) missing.push_back("'" + n + "'");
    return j;
  };
  for (auto item : d) {
    const std::string key = item.first.cast<std::string>();
    py::handle v = item.second;
    if (key == "pelvis") m.pelvis = index(v);
    else if (key == "chest") m.chest = index(v);
    else if (key == "head") m.head = index(v);
    else if (key == "spine" || key == "neck") {
      std::vector<int>& chain = key == "spine" ? m.spine : m.neck;
      if (!v.is_none()) {
        for (auto n : v.cast<py::list>()) {
          const int j = index(n);
          if (j >= 0) chain.push_back(j);
        }
      }
    } else {
      bool found = false;
      for (int side : {mp::Left, mp::Right}) {
        for (int role = 0; role < mp::kLimbRoleCount; ++role) {
          if (key == limb_key(side, role)) {
            m.limb[side][role] = index(v);
            found = true;
          }
        }
      }
      if (!found) unknown.push_back("'" + key + "'");
    }
  }
  std::string msg;
  auto join = [](const std::vector<std::string>& v) {
    std::string out;
    for (size_t k = 0; k < v.size(); ++k) out += (k ? ", " : "") + v[k];
    return out;
  };
  if (!missing.empty()) {
    msg += which + " mapping names joints that skeleton '" + s.joints[0].name + "' does not have: " + join(missing) +
           ". Its joints: " + join(s.names());
  }
  if (!unknown.empty()) msg += (msg.empty() ? "" : "; ") + which + " mapping has unknown roles: " + join(unknown);
  if (!msg.empty()) throw mp::Error(msg);
  mp::validate_humanoid(s, m);
  return m;
}

py::dict info_to_dict(const mp::RetargetInfo& i) {
  py::dict d;
  d["leg_ratio"] = i.leg_ratio;
  d["source_floor"] = i.source_floor;
  d["floor_shift"] = i.floor_shift;
  d["pairs"] = i.pairs;
  d["unmapped_target"] = i.unmapped_target;
  d["unmapped_source"] = i.unmapped_source;
  d["doubtful"] = i.doubtful;
  d["ik_frames"] = i.ik_frames;
  return d;
}

mp::RetargetTarget make_target(const mp::Skeleton& target, const py::dict& target_roles,
                               const std::string& position_mode, const mp::Database* target_motion) {
  mp::RetargetTarget t;
  t.skeleton = target;
  t.map = roles_from_dict(target, target_roles, "target");
  t.position_mode = position_mode == "add" ? mp::PositionMode::Add : mp::PositionMode::Replace;
  t.motion = target_motion;
  return t;
}

mp::ContactOptions contact_options(double height_tolerance, double speed_threshold, double min_duration,
                                   double blend_time) {
  mp::require(height_tolerance > 0 && speed_threshold > 0 && min_duration >= 0 && blend_time >= 0,
              "contact parameters must be positive (height_tolerance, speed_threshold) or non-negative");
  mp::ContactOptions o;
  o.height_tolerance = height_tolerance;
  o.speed_threshold = speed_threshold;
  o.min_duration = min_duration;
  o.blend_time = blend_time;
  return o;
}

}  // namespace

MP_BINDINGS_ORDERED(retarget, 60) {
  m.def("split_joint_name", [](const std::string& n) {
    const auto p = mp::split_joint_name(n);
    return py::make_tuple(p.side < 0 ? py::object(py::none()) : py::object(py::str(mp::side_name(p.side))), p.base);
  }, py::arg("name"), "(side 'left'/'right'/None, base) of a joint name, as the role finder sees it.");

  m.def("find_humanoid", [](const mp::Skeleton& s) {
    const auto map = mp::find_humanoid(s);
    return py::make_tuple(roles_to_dict(s, map), map.doubtful);
  }, py::arg("skeleton"), "Humanoid roles from joint names and hierarchy: (roles dict, doubtful notes).");

  m.def("validate_roles", [](const mp::Skeleton& s, const py::dict& roles) {
    roles_from_dict(s, roles, "the");
  }, py::arg("skeleton"), py::arg("roles"));

  m.def("leg_length", [](const mp::Skeleton& s, const py::dict& roles) {
    return mp::leg_length(s, roles_from_dict(s, roles, "the"));
  }, py::arg("skeleton"), py::arg("roles"));

  py::class_<mp::RetargetCalibration>(m, "RetargetCalibration",
      "Twists measured once in a reference motion (calibrate_retarget), reused by retarget_core calls so that\n"
      "each retargeted take depends only on itself, not on the batch it came in.")
      .def_readonly("doubtful", &mp::RetargetCalibration::doubtful)
      .def_readonly("reference_frames", &mp::RetargetCalibration::reference_frames)
      .def_property_readonly("target_joint_names", [](const mp::RetargetCalibration& c) {
        return c.target_skeleton.names();
      })
      .def_property_readonly("target_moving", [](const mp::RetargetCalibration& c) {
        py::array_t<bool> out(static_cast<py::ssize_t>(c.target_moving.size()));
        for (size_t k = 0; k < c.target_moving.size(); ++k) out.mutable_data()[k] = c.target_moving[k] != 0;
        return out;
      }, "Per target joint: a role joint, or a copied joint the reference moves.");

  m.def("calibrate_retarget", [](const mp::Database& reference, const py::dict& source_roles,
                                 const mp::Skeleton& target, const py::dict& target_roles,
                                 const mp::Database* target_motion, bool hinge_twist) {
    const mp::RetargetTarget t = make_target(target, target_roles, "replace", target_motion);
    const mp::HumanoidMap sm = roles_from_dict(reference.skeleton, source_roles, "source");
    mp::RetargetOptions o;
    o.hinge_twist = hinge_twist;
    py::gil_scoped_release release;
    return mp::calibrate_retarget(reference, sm, t, o);
  }, py::arg("reference"), py::arg("source_roles"), py::arg("target"), py::arg("target_roles"),
     py::arg("target_motion") = nullptr, py::arg("hinge_twist") = true);

  m.def("retarget_core", [](const mp::Database& source, const py::dict& source_roles, const mp::Skeleton& target,
                            const py::dict& target_roles, const std::string& position_mode,
                            const mp::Database* target_motion, bool hinge_twist, bool place_on_floor, bool foot_ik,
                            double height_tolerance, double speed_threshold, double min_duration, double blend_time,
                            const mp::RetargetCalibration* calibration) {
    const mp::RetargetTarget t = make_target(target, target_roles, position_mode, target_motion);
    const mp::HumanoidMap sm = roles_from_dict(source.skeleton, source_roles, "source");
    mp::RetargetOptions o;
    o.hinge_twist = hinge_twist;
    o.place_on_floor = place_on_floor;
    o.foot_ik = foot_ik;
    o.contacts = contact_options(height_tolerance, speed_threshold, min_duration, blend_time);
    mp::RetargetInfo info;
    mp::Database out;
    {
      py::gil_scoped_release release;
      out = mp::retarget(source, sm, t, o, &info, calibration);
    }
    return py::make_tuple(std::move(out), info_to_dict(info));
  }, py::arg("source"), py::arg("source_roles"), py::arg("target"), py::arg("target_roles"),
     py::arg("position_mode") = "replace", py::arg("target_motion") = nullptr, py::arg("hinge_twist") = true,
     py::arg("place_on_floor") = true, py::arg("foot_ik") = false, py::arg("height_tolerance") = 0.06,
     py::arg("speed_threshold") = 0.5, py::arg("min_duration") = 0.05, py::arg("blend_time") = 0.1,
     py::arg("calibration") = nullptr);

  m.def("detect_floor", [](py::array_t<double, py::array::c_style | py::array::forcecast> positions,
                           const std::vector<int>& foot_points, double fps, double leg_length, int up) {
    mp::require(positions.ndim() == 3 && positions.shape(2) == 3, "positions must be frames x joints x 3");
    return mp::detect_floor(positions.data(), static_cast<int>(positions.shape(0)), static_cast<int>(positions.shape(1)),
                            foot_points, fps, leg_length, up);
  }, py::arg("positions"), py::arg("foot_points"), py::arg("fps"), py::arg("leg_length"), py::arg("up") = 1);

  m.def("foot_contacts", [](py::array_t<double, py::array::c_style | py::array::forcecast> positions, int ankle,
                            double floor, double fps, double leg_length, int up, double height_tolerance,
                            double speed_threshold, double min_duration) {
    mp::require(positions.ndim() == 3 && positions.shape(2) == 3, "positions must be frames x joints x 3");
    const auto o = contact_options(height_tolerance, speed_threshold, min_duration, 0.0);
    const auto flags = mp::foot_contacts(positions.data(), static_cast<int>(positions.shape(0)),
                                         static_cast<int>(positions.shape(1)), ankle, floor, fps, leg_length, o, up);
    py::array_t<bool> out(static_cast<py::ssize_t>(flags.size()));
    for (size_t k = 0; k < flags.size(); ++k) out.mutable_data()[k] = flags[k] != 0;
    return out;
  }, py::arg("positions"), py::arg("ankle"), py::arg("floor"), py::arg("fps"), py::arg("leg_length"),
     py::arg("up") = 1, py::arg("height_tolerance") = 0.06, py::arg("speed_threshold") = 0.5,
     py::arg("min_duration") = 0.05);
}
