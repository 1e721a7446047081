#pragma once
// ConnectParams (props/connect.h) from Python keyword arguments or a dict of
// its field names: one reading for every binding that takes them (the props
// connect call, the crowd and the layout random walk). An unknown key or a
// bad pose_metric is an mp::Error naming it; values are then checked by
// props::validate_connect_params.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>
#include <vector>

#include "common/error.h"
#include "props/connect.h"

namespace mp::bindings {

inline props::ConnectParams connect_params_from(const pybind11::dict& options) {
  namespace py = pybind11;
  props::ConnectParams p;
  for (auto item : options) {
    const std::string key = py::str(item.first);
    const py::handle v = item.second;
    if (key == "max_position_edit") p.max_position_edit = v.cast<double>();
    else if (key == "position_edit_per_metre") p.position_edit_per_metre = v.cast<double>();
    else if (key == "max_heading_edit") p.max_heading_edit = v.cast<double>();
    else if (key == "heading_edit_per_metre") p.heading_edit_per_metre = v.cast<double>();
    else if (key == "pose_threshold") p.pose_threshold = v.cast<double>();
    else if (key == "pose_metric") {
      const std::string m = py::str(v);
      if (m == "rotations") p.pose_metric = props::ConnectParams::PoseMetric::Rotations;
      else if (m == "positions") p.pose_metric = props::ConnectParams::PoseMetric::Positions;
      else throw Error("connect option pose_metric must be 'rotations' or 'positions', not '" + m + "'");
    }
    else if (key == "joint_weights") p.joint_weights = v.cast<std::vector<double>>();
    else if (key == "clearance") p.clearance = v.cast<double>();
    else if (key == "min_length") p.min_length = v.cast<double>();
    else if (key == "joint_clearance") p.joint_clearance = v.cast<double>();
    else if (key == "widen_steps") p.widen_steps = v.cast<int>();
    else if (key == "widen_pose_factor") p.widen_pose_factor = v.cast<double>();
    else if (key == "widen_edit_factor") p.widen_edit_factor = v.cast<double>();
    else if (key == "max_bridges_per_portal") p.max_bridges_per_portal = v.cast<int>();
    else
      throw Error("connect option '" + key + "' is unknown (max_position_edit, position_edit_per_metre, "
                  "max_heading_edit, heading_edit_per_metre, pose_threshold, pose_metric, joint_weights, clearance, "
                  "min_length, joint_clearance, widen_steps, widen_pose_factor, widen_edit_factor, "
                  "max_bridges_per_portal)");
  }
  props::validate_connect_params(p);
  return p;
}

}  // namespace mp::bindings
