#pragma once
// ConnectParams (props/connect.h) from Python keyword arguments or a dict of
// its field names (bindings/params.h): one reading for every binding that
// takes them (the props connect call, the crowd and the layout random walk).
// An unknown key or a bad pose_metric is an mp::Error naming it; values are
// then checked by props::validate_connect_params.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>
#include <vector>

#include "bindings/params.h"
#include "common/error.h"
#include "props/connect.h"

namespace mp::bindings {

inline props::ConnectParams connect_params_from(const pybind11::dict& options) {
  using C = props::ConnectParams;
  using P = Params<C>;
  static const P params = [] {
    P q("connect options");
    q.field("max_position_edit", &C::max_position_edit).field("position_edit_per_metre", &C::position_edit_per_metre)
        .field("max_heading_edit", &C::max_heading_edit).field("heading_edit_per_metre", &C::heading_edit_per_metre)
        .field("pose_threshold", &C::pose_threshold)
        .custom("pose_metric", [](C& c, pybind11::handle v, const std::string& what) {
          const std::string m = P::value<std::string>(v, what, "pose_metric");
          if (m == "rotations") c.pose_metric = C::PoseMetric::Rotations;
          else if (m == "positions") c.pose_metric = C::PoseMetric::Positions;
          else throw Error("connect option pose_metric must be 'rotations' or 'positions', not '" + m + "'");
        })
        .field("joint_weights", &C::joint_weights).field("clearance", &C::clearance)
        .field("min_length", &C::min_length).field("joint_clearance", &C::joint_clearance)
        .field("widen_steps", &C::widen_steps).field("widen_pose_factor", &C::widen_pose_factor)
        .field("widen_edit_factor", &C::widen_edit_factor)
        .field("max_bridges_per_portal", &C::max_bridges_per_portal)
        .field("motion_search_below", &C::motion_search_below).field("motion_candidates", &C::motion_candidates)
        .field("motion_search_length", &C::motion_search_length).field("threads", &C::threads);
    return q;
  }();
  const C p = params.read(options);
  props::validate_connect_params(p);
  return p;
}

}  // namespace mp::bindings
