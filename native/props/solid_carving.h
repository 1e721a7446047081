#pragma once
// A prop's solids carved out of the space the motion left free: the
// captured body never went inside the prop, so over every spot of the
// ground the prop reaches at most up to the lowest joint that passed over
// it. A rectangle the evidence suggests (a support level's footprint, a
// seat, an obstacle) keeps only the cells where the prop can stand almost
// as high as the evidence says, and those cells are covered by a few large
// boxes: a box is split around the space the body passed through, never
// shrunk until the body fits (which turns a platform into a post).
// Used by support_levels.h and box_suggest.h.
#include <vector>

#include "library/patch.h"
#include "motion/database.h"
#include "props/prop_box.h"

namespace mp::props {

// Lowest height above the floor any body joint (body_joints) reached over
// each cell of a grid on the ground, in a frame turned by `yaw` (u along
// the yaw, v to its left). Joints are followed along the straight path
// between consecutive frames, so a foot moving fast over an edge is seen
// between frames as well (at least as finely as a capture at several times
// the rate).
struct Clearance {
  double yaw = 0;
  double u0 = 0, v0 = 0;  // the grid's minimum corner [m]
  double cell = 0.02;     // cell size [m]
  int nu = 0, nv = 0;
  std::vector<float> low;  // nu x nv, u fastest; +infinity where no joint passed

  double low_at(int iu, int iv) const { return low[static_cast<size_t>(iv) * nu + iu]; }
  double u_of(int iu) const { return u0 + cell * iu; }
  double v_of(int iv) const { return v0 + cell * iv; }
  int iu_of(double u) const;  // cell index (clamped to the grid)
  int iv_of(double v) const;
};

// A rectangle the prop may fill (in the yaw frame), how high the evidence
// says it is, and how much lower its top may be made where the motion asks
// for it (cells where a joint passed lower are left free).
struct SolidTarget {
  double min_u = 0, min_v = 0, max_u = 0, max_v = 0;
  double top = 0;         // above the floor [m]
  double lowest_top = 0;  // [m], <= top
};

struct CarveParams {
  // Joints may go this far into a solid [m] [>= 0]: a few millimetres, as
  // building the patch bends its connections by a centimetre or two.
  double keep_out = 0.005;
  double min_side = 0.1;    // narrower boxes are not kept (no foot stands on them) [m] [> 0]
  double min_area = 0.01;   // smaller boxes are not kept [m^2] [> 0]
  double min_fraction = 0.2;  // a box after the first covers at least this fraction of its area (no slivers) [0..1]
  double prefer_higher = 0.8; // a box keeps a higher top when it loses less than 1 - this of its area by it [0..1]
  int max_boxes = 4;          // per target [>= 1]
};

// The grid covering [min_u, max_u] x [min_v, max_v] (a cell more on each
// side; cells grown when the area would need more than 4 million),
// from frames [first, first + count) of `world` (forward_kinematics_all(db,
// true) of the whole database).
Clearance motion_clearance(const Database& db, const std::vector<double>& world, int first, int count, double yaw,
                           double floor, double min_u, double min_v, double max_u, double max_v, double cell = 0.02);

// The boxes (yaw frame, z from the floor) that fill the target's free
// cells, largest first; each box's top is the target's top lowered to keep
// every joint over it within keep_out (tried at four heights down to the
// lowest top; the highest is kept unless it loses a fifth of the area).
// Empty when nothing is left.
std::vector<Patch::Solid> carve_target(const Clearance& c, const SolidTarget& target, const CarveParams& params = {});

// The deepest any body joint of frames [first, first + count) goes into
// the solids (yaw frame, z from the floor; support_levels.h depth_in) [m].
double deepest_joint(const Database& db, const std::vector<double>& world, int first, int count, double yaw,
                     double floor, const std::vector<Patch::Solid>& solids);

// Solids in the yaw frame -> their bounding box as a PropBox standing on
// `floor` (take ground frame) and the solids in its box frame (origin at
// its minimum corner, z from its bottom; prop_box.h).
PropBox frame_solids(std::vector<Patch::Solid>& solids, double yaw, double floor);

}  // namespace mp::props
