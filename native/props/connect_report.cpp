#include "props/connect_report.h"

#include <cmath>
#include <cstdio>

namespace mp::props {

namespace {

std::string num(double v, int digits = 2) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

// Why one direction (into the patch or out of it) found no bridge, and what
// would help; both empty when it found one.
void explain_side(const ConnectReport& r, const ConnectParams& p, bool into, std::string& why, std::string& help) {
  const int d = into ? 0 : 1;
  const std::string portal = into ? "entry" : "exit", portals = into ? "entries" : "exits";
  const std::string unit = p.pose_metric == ConnectParams::PoseMetric::Positions ? " m" : " weighted rad";
  long near = 0, matches = 0, through = 0, bridges = 0, count = 0;
  const PortalReport* closest = nullptr;
  for (const PortalReport& q : r.portals) {
    if (q.into_patch != into) continue;
    ++count;
    near += q.near_samples;
    matches += q.pose_matches;
    through += q.through_solid;
    bridges += q.bridges;
    if (q.closest_pose >= 0 && (!closest || q.closest_pose < closest->closest_pose)) closest = &q;
  }
  if (bridges > 0) return;
  const std::string widened =
      r.widen_steps[d] > 0 ? " (widened from " + num(p.pose_threshold) + unit + " in " +
                                 std::to_string(r.widen_steps[d]) + " steps)"
                           : std::string();
  if (count == 0) {
    why = "no bridge " + std::string(into ? "into" : "out of") + " the patch: it has no " + portal +
          " on a face that meets the floor";
    help = "rebuild the patch from takes that " + std::string(into ? "walk up to" : "walk away from") + " the prop";
    return;
  }
  const std::string side = into ? "no bridge into the patch: " : "no bridge out of the patch: ";
  if (near == 0) {
    why = side + "no floor tile motion passes any of its " + std::to_string(count) + " " + portals + " within " +
          num(r.max_position_edit[d]) + " m and " + num(r.max_heading_edit[d]) +
          " rad of its heading (neighbouring cells empty, or the prop at the floor's edge?)";
    help = "move the prop onto open floor (walkable cells of the same tile on every side of it)";
    return;
  }
  const std::string where = closest ? " (" + portal + " " + std::to_string(closest->portal) + " of part " +
                                          std::to_string(closest->part) + " at " + num(closest->x) + ", " +
                                          num(closest->y) + ")"
                                    : std::string();
  if (matches == 0 && closest) {
    const double c = closest->closest_pose;
    const double suggest = std::ceil(c * 1.05 / 0.05) * 0.05;
    why = side + "the closest floor pose is " + num(c) + unit + " from the patch " + portal + "'s pose" + where +
          ", above the pose threshold " + num(r.pose_threshold[d]) + unit + widened;
    help = "raise pose_threshold to " + num(suggest) + " (connect option pose_threshold=" + num(suggest) +
           "), rebuild the patch with a larger --margin so its " + portals + " lie where the take still walks, or " +
           "capture a take that " + (into ? "walks up to" : "walks away from") + " the prop";
    return;
  }
  why = side + "all " + std::to_string(matches) + " floor motions with a similar pose" + where +
        " bring the pelvis within " + num(p.clearance) + " m or a joint within " + num(p.joint_clearance) +
        " m of the solid (" + std::to_string(through) + " tried)";
  help = "rebuild the patch with a larger --margin (" + portals + " farther from the solid), or check the solid's size";
}

}  // namespace

ConnectParams widened(const ConnectParams& p, int step) {
  ConnectParams q = p;
  if (step <= 0 || p.widen_steps <= 0) return q;
  const double t = std::min(1.0, static_cast<double>(step) / p.widen_steps);
  const double kp = 1 + (p.widen_pose_factor - 1) * t, ke = 1 + (p.widen_edit_factor - 1) * t;
  q.pose_threshold = p.pose_threshold * kp;
  q.max_position_edit = p.max_position_edit * ke;
  q.position_edit_per_metre = p.position_edit_per_metre * ke;
  q.max_heading_edit = p.max_heading_edit * ke;
  q.heading_edit_per_metre = p.heading_edit_per_metre * ke;
  return q;
}

void explain_connect(ConnectReport& r, const ConnectParams& p, const std::string& who) {
  std::string why_in, help_in, why_out, help_out;
  explain_side(r, p, true, why_in, help_in);
  explain_side(r, p, false, why_out, help_out);
  r.problem.clear();
  r.advice.clear();
  if (why_in.empty() && why_out.empty()) return;
  r.problem = who + " cannot be used: " + why_in + (why_in.empty() || why_out.empty() ? "" : "; ") + why_out;
  r.advice = help_in + (help_in.empty() || help_out.empty() || help_in == help_out ? "" : "; or ") +
             (help_in == help_out ? "" : help_out);
}

}  // namespace mp::props
