#pragma once
// connect_prop's account of itself (connect.h, library/prop_links.h
// ConnectReport): the thresholds of each widening step, and, when a prop
// cannot be joined, why in words (which side, the closest pose found) and
// what would help. One place for the wording, so check, simulate and the
// add-on say the same thing.
#include <string>

#include "library/prop_links.h"
#include "props/connect.h"

namespace mp::props {

// The thresholds of widening step `step` of `widen_steps`: pose_threshold
// and the four edit tolerances scaled linearly from x1 (step 0) to
// x widen_pose_factor / x widen_edit_factor (the last step).
ConnectParams widened(const ConnectParams& p, int step);

// Fills r.problem and r.advice from r.portals and the thresholds used (both
// left empty when bridges lead into and out of the prop). `who` names the
// prop ("prop 'bench'").
void explain_connect(ConnectReport& r, const ConnectParams& p, const std::string& who);

}  // namespace mp::props
