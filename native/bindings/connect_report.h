#pragma once
// ConnectReport (library/prop_links.h) as a Python dict: one writing for the
// props connect call and the crowd / layout walk statistics.
#include <pybind11/pybind11.h>

#include "library/prop_links.h"

namespace mp::bindings {

inline pybind11::dict connect_report_dict(const ConnectReport& r) {
  namespace py = pybind11;
  py::dict d;
  const char* names[2] = {"into", "out"};
  for (int k = 0; k < 2; ++k) {
    py::dict t;
    t["pose_threshold"] = r.pose_threshold[k];
    t["max_position_edit"] = r.max_position_edit[k];
    t["max_heading_edit"] = r.max_heading_edit[k];
    t["widen_steps"] = r.widen_steps[k];
    d[names[k]] = t;
  }
  py::list portals;
  for (const PortalReport& q : r.portals) {
    py::dict p;
    p["into"] = q.into_patch;
    p["part"] = q.part;
    p["portal"] = q.portal;
    p["x"] = q.x;
    p["y"] = q.y;
    p["near_samples"] = q.near_samples;
    p["closest_pose"] = q.closest_pose < 0 ? py::object(py::none()) : py::object(py::float_(q.closest_pose));
    p["pose_matches"] = q.pose_matches;
    p["through_solid"] = q.through_solid;
    p["bridges"] = q.bridges;
    p["motion_bridges"] = q.motion_bridges;
    portals.append(p);
  }
  d["portals"] = portals;
  d["problem"] = r.problem;
  d["advice"] = r.advice;
  return d;
}

}  // namespace mp::bindings
