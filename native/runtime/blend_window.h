#pragma once
// How long a junction's decaying offset lasts (crowd_synthesis.cpp), chosen
// per junction from the offset itself: a small pose difference dies out in
// the base half-life (CrowdParams::blend_halflife), a larger one (a prop's
// bridge cut at a looser pose threshold than the tiles' similarity) over a
// longer window, so the acceleration the blend adds stays within a budget
// taken from the library's own motion.
//
// The offset decays as a critically damped spring of rate y [1/s]:
// x(t) = (x0 + (v0 + y x0) t) e^(-y t), whose acceleration at the junction
// is at most y^2 |x0| + 2 y |v0|. Rotation offsets are weighed by the reach
// of the joint they turn (its farthest descendant at rest), so x0 and v0
// are what the offset moves a joint [m, m/s]. The budget is
// kAccelShare x the library motion's p99.9 joint acceleration
// (measure.h, over consecutive capture frames).
#include <cstdint>
#include <vector>

#include "library/patch.h"
#include "runtime/measure.h"

namespace mp {

struct BlendWindow {
  // Measured on the development prop takes (docs/runtime.md): a budget of
  // the whole p99.9 and windows up to 3x keep the blend's own acceleration
  // below the source's; longer windows let the offset linger and the feet
  // slide more.
  static constexpr double kAccelShare = 1.0;  // share of the source's p99.9 acceleration a blend may add
  static constexpr double kLongest = 3.0;     // longest window, x the base half-life
  float base_rate = 0, min_rate = 0;  // [1/s] spring rates of the base and the longest window
  float accel_budget = 0;             // [m/s^2]
  std::vector<float> lever;           // per offset slot (slot 0: the pelvis) [m]
};

// halflife [s, > 0]: the base window. Reads a spread sample of the
// library's connections (measure_source) once.
BlendWindow make_blend_window(const Library& lib, const MeasureSetup& setup, double halflife);

// The spring rate [1/s] for offsets off_x ((J + 1) x 3: rotation vectors
// [rad], then the root position [m]) and their rates off_v [rad/s, m/s];
// slots with skip[j] set (joints that play their source) are left out.
float junction_rate(const BlendWindow& w, const float* off_x, const float* off_v, int J, const std::uint8_t* skip);

// The rate of change d of a rotation offset x [rad] (a rotation vector, the
// output being exp(x) * source) that turns exp(x) at the world-side rate w:
// exp(x + d dt) = exp(w dt) exp(x) to first order, d = J_l(x)^-1 w with
// J_l the left Jacobian of exp. Turns about x pass through unchanged;
// across a large offset (a 90-degree knee at a prop join) they do not,
// so setting d = w left the junction with a velocity jump.
rt::V3 offset_rate_for_turn(rt::V3 x, rt::V3 w);

}  // namespace mp
