#include "props/connect_clearance.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"

namespace mp::props {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Whether a frame's joint rectangle [lo_x, hi_x] x [lo_y, hi_y] (about the
// pelvis ground point, in the body's own frame), placed at (X, Y) and turned
// by (c, s) = (cos, sin) of its heading, misses box b grown by g, seen from
// the box: then no joint of the frame can be inside it.
bool rectangle_misses(const PlacedBox& b, double X, double Y, double c, double s, double lo_x, double lo_y,
                      double hi_x, double hi_y, double g) {
  double lo_u = 1e300, hi_u = -1e300, lo_v = 1e300, hi_v = -1e300;
  for (int corner = 0; corner < 4; ++corner) {
    const double px = corner & 1 ? hi_x : lo_x, py = corner & 2 ? hi_y : lo_y;
    const double wx = X + c * px - s * py - b.x, wy = Y + s * px + c * py - b.y;
    const double u = b.c * wx + b.s * wy, v = -b.s * wx + b.c * wy;
    lo_u = std::min(lo_u, u);
    hi_u = std::max(hi_u, u);
    lo_v = std::min(lo_v, v);
    hi_v = std::max(hi_v, v);
  }
  return hi_u <= b.box.min_x - g || lo_u >= b.box.max_x + g || hi_v <= b.box.min_y - g || lo_v >= b.box.max_y + g;
}

// cos and sin at -pi + k * 2 pi / kTurnSteps, k = 0..kTurnSteps: the same
// for every placement, so made once (an immutable table, built on first
// use; C++11 makes that thread-safe) instead of per JointClearance.
struct TurnTable {
  static constexpr int kSteps = JointClearance::kTurnSteps;
  double cos[kSteps + 1], sin[kSteps + 1];
  TurnTable() {
    for (int k = 0; k <= kSteps; ++k) {
      const double a = -kPi + k * (2 * kPi / kSteps);
      cos[k] = std::cos(a);
      sin[k] = std::sin(a);
    }
  }
};

const TurnTable& turn_table() {
  static const TurnTable table;
  return table;
}

}  // namespace

double PlacedBox::footprint_distance(double X, double Y) const {
  const double dx = X - x, dy = Y - y;
  const double u = c * dx + s * dy, v = -s * dx + c * dy;
  const double du = std::max({box.min_x - u, 0.0, u - box.max_x});
  const double dv = std::max({box.min_y - v, 0.0, v - box.max_y});
  return std::sqrt(du * du + dv * dv);
}

JointClearance::JointClearance(std::shared_ptr<const FramePositions> table, std::vector<PlacedBox> boxes,
                               double margin)
    : table_(std::move(table)), boxes_(std::move(boxes)), margin_(margin) {
  require(table_ != nullptr, "connect: no joint-position table");
  require(std::isfinite(margin) && margin >= 0, "connect: joint_clearance must be finite and >= 0");
  for (float r : table_->reach) max_reach_ = std::max(max_reach_, static_cast<double>(r));
  low_z_ = 1e300;
  high_z_ = -1e300;
  for (const PlacedBox& b : boxes_) {
    low_z_ = std::min(low_z_, b.box.min_z - margin_);
    high_z_ = std::max(high_z_, b.box.max_z + margin_);
  }
  for (const PlacedBox& b : boxes_) box_yaw_.push_back(std::atan2(b.s, b.c));
}

double JointClearance::reach_at_box_heights(int f) const {
  const float* p = table_->frame(f);
  double reach2 = 0;
  for (int j = 0; j < table_->joints; ++j) {
    const double pz = p[3 * j + 2];
    if (pz <= low_z_ || pz >= high_z_) continue;  // depth_impl: inside needs z0 < pz < z1
    const double px = p[3 * j], py = p[3 * j + 1];
    reach2 = std::max(reach2, px * px + py * py);
  }
  return std::sqrt(reach2);
}

JointClearance::AtHeights JointClearance::at_heights(int f, std::vector<std::int32_t>& joint_list) const {
  const float* p = table_->frame(f);
  AtHeights at;
  at.first = static_cast<std::int32_t>(joint_list.size());
  double reach2 = 0;
  bool any = false;
  for (int j : table_->low_first) {
    const double pz = p[3 * j + 2];
    if (pz <= low_z_ || pz >= high_z_) continue;  // as reach_at_box_heights
    const float px = p[3 * j], py = p[3 * j + 1];
    const double dx = px, dy = py;
    reach2 = std::max(reach2, dx * dx + dy * dy);
    at.lo_x = any ? std::min(at.lo_x, px) : px;
    at.hi_x = any ? std::max(at.hi_x, px) : px;
    at.lo_y = any ? std::min(at.lo_y, py) : py;
    at.hi_y = any ? std::max(at.hi_y, py) : py;
    any = true;
    joint_list.push_back(j);
  }
  at.count = static_cast<std::int32_t>(joint_list.size()) - at.first;
  at.reach = std::sqrt(reach2);
  return at;
}

// depth_impl with stop_at_first over the joints at the boxes' heights only:
// a joint outside them has dz <= 0 for every box, so it never decides.
bool JointClearance::clear(int f, double X, double Y, double yaw, const AtHeights& at,
                           const std::int32_t* joint_list) const {
  if (at.count == 0) return true;
  // (+1e-9 m: rounding; the bound stays looser than the joints allow.)
  const double reach = at.reach + 1e-9 + margin_ * std::sqrt(2.0);
  const float* p = table_->frame(f);
  double c = 0, s = 0;
  bool turned = false;
  for (const PlacedBox& b : boxes_) {
    if (b.footprint_distance(X, Y) > reach) continue;
    if (!turned) {
      c = std::cos(yaw);
      s = std::sin(yaw);
      turned = true;
    }
    if (!box_clear(b, p, X, Y, c, s, at, joint_list)) return false;
  }
  return true;
}

bool JointClearance::box_clear(const PlacedBox& b, const float* p, double X, double Y, double c, double s,
                               const AtHeights& at, const std::int32_t* joint_list) const {
  const double g = margin_;
  if (rectangle_misses(b, X, Y, c, s, at.lo_x, at.lo_y, at.hi_x, at.hi_y, g)) return true;
  const double x0 = b.box.min_x - g, x1 = b.box.max_x + g, y0 = b.box.min_y - g, y1 = b.box.max_y + g;
  const double z0 = b.box.min_z - g, z1 = b.box.max_z + g;
  for (std::int32_t k = 0; k < at.count; ++k) {
    const int j = joint_list[at.first + k];
    const double pz = p[3 * j + 2];
    const double dz = std::min(pz - z0, z1 - pz);
    if (dz <= 0) continue;
    const double px = p[3 * j], py = p[3 * j + 1];
    const double wx = X + c * px - s * py - b.x, wy = Y + s * px + c * py - b.y;
    const double u = b.c * wx + b.s * wy;
    const double du = std::min(u - x0, x1 - u);
    if (du <= 0) continue;
    const double v = -b.s * wx + b.c * wy;
    if (std::min({du, std::min(v - y0, y1 - v), dz}) > 0) return false;
  }
  return true;
}

// clear(...at...)'s arithmetic for one box.
bool JointClearance::box_clear_exact(const PlacedBox& b, int f, double X, double Y, double yaw, const AtHeights& at,
                                     const std::int32_t* joint_list) const {
  const double reach = at.reach + 1e-9 + margin_ * std::sqrt(2.0);
  if (b.footprint_distance(X, Y) > reach) return true;
  return box_clear(b, table_->frame(f), X, Y, std::cos(yaw), std::sin(yaw), at, joint_list);
}

// A joint at distance r from the pelvis ground point, turned by the table's
// heading relative to the box instead of the true one (at most half a step
// apart), moves at most r x the half step; the widened tests below never
// clear a frame the exact ones would block, and what they cannot clear is
// tested exactly, so the answer is clear()'s.
bool JointClearance::clear_of_box(size_t bi, int f, double X, double Y, double yaw, const AtHeights& at,
                                  const std::int32_t* joint_list) const {
  if (at.count == 0) return true;
  const PlacedBox& b = boxes_[bi];
  double turn = yaw - box_yaw_[bi];  // the body's heading in the box frame
  if (turn <= -kPi) turn += 2 * kPi;
  if (turn > kPi) turn -= 2 * kPi;
  const double t = (turn + kPi) * (kTurnSteps / (2 * kPi));
  if (!(t >= 0 && t <= kTurnSteps)) return box_clear_exact(b, f, X, Y, yaw, at, joint_list);
  const auto k = static_cast<size_t>(t + 0.5);
  const TurnTable& turns = turn_table();
  const double c = turns.cos[k], s = turns.sin[k];
  constexpr double kHalfStep = kPi / kTurnSteps * (1 + 1e-6);
  const double slack = (at.reach + 1e-6) * kHalfStep + 1e-7;  // per joint
  const double g = margin_;
  const double x0 = b.box.min_x - g, x1 = b.box.max_x + g, y0 = b.box.min_y - g, y1 = b.box.max_y + g;
  // The pelvis ground point in the box frame, then the joints' rectangle
  // turned into it: its bounds there (its corners lie up to sqrt(2) x the
  // reach from the pelvis, so they move up to sqrt(2) x the slack).
  const double wx = X - b.x, wy = Y - b.y;
  const double u0 = b.c * wx + b.s * wy, v0 = -b.s * wx + b.c * wy;
  const double mx = 0.5 * (static_cast<double>(at.lo_x) + at.hi_x), my = 0.5 * (static_cast<double>(at.lo_y) + at.hi_y);
  const double ex = 0.5 * (static_cast<double>(at.hi_x) - at.lo_x), ey = 0.5 * (static_cast<double>(at.hi_y) - at.lo_y);
  const double uc = u0 + c * mx - s * my, vc = v0 + s * mx + c * my;
  const double hu = std::abs(c) * ex + std::abs(s) * ey, hv = std::abs(s) * ex + std::abs(c) * ey;
  const double gr = std::sqrt(2.0) * slack;
  if (uc + hu <= x0 - gr || uc - hu >= x1 + gr || vc + hv <= y0 - gr || vc - hv >= y1 + gr) return true;
  const float* p = table_->frame(f);
  const double z0 = b.box.min_z - g, z1 = b.box.max_z + g;
  for (std::int32_t n = 0; n < at.count; ++n) {
    const int j = joint_list[at.first + n];
    const double pz = p[3 * j + 2];
    if (std::min(pz - z0, z1 - pz) <= 0) continue;  // as box_clear: no turn involved
    const double px = p[3 * j], py = p[3 * j + 1];
    const double u = u0 + c * px - s * py;
    if (std::min(u - x0, x1 - u) + slack <= 0) continue;
    const double v = v0 + s * px + c * py;
    if (std::min(v - y0, y1 - v) + slack <= 0) continue;
    return box_clear_exact(b, f, X, Y, yaw, at, joint_list);  // this joint may be inside: decide exactly
  }
  return true;
}

JointsAtHeights joints_at_heights(const JointClearance& body) {
  JointsAtHeights out;
  out.table = &body.table();
  out.low_z = body.low_z();
  out.high_z = body.high_z();
  out.frames.resize(static_cast<size_t>(body.table().frames));
  for (int f = 0; f < body.table().frames; ++f) out.frames[static_cast<size_t>(f)] = body.at_heights(f, out.joints);
  return out;
}

bool JointClearance::clear(int f, double X, double Y, double yaw) const {
  return depth_impl(f, X, Y, yaw, true) <= 0;
}

double JointClearance::depth(int f, double X, double Y, double yaw) const {
  return depth_impl(f, X, Y, yaw, false);
}

// Depth of a point inside a box grown by g: the distance to its nearest
// face (> 0 inside); <= 0 outside. The worst joint's depth is the maximum
// over joints of the smallest of six face distances; a joint is dropped as
// soon as one of them (height first: most joints of a frame are above a
// low box, or below a high one) cannot beat the worst so far (with
// stop_at_first, cannot be > 0), so most joints cost two subtractions.
double JointClearance::depth_impl(int f, double X, double Y, double yaw, bool stop_at_first) const {
  const double g = margin_;
  // A joint inside a footprint grown by g lies at most g * sqrt(2) (at a
  // corner) from the footprint itself.
  const double reach = table_->reach[static_cast<size_t>(f)] + g * std::sqrt(2.0);
  const float* p = table_->frame(f);
  const float* fb = table_->bounds.data() + static_cast<size_t>(f) * 6;
  double c = 0, s = 0;
  bool turned = false;
  double worst = -1e300;
  for (const PlacedBox& b : boxes_) {
    // The whole body is farther from this box than any joint reaches.
    if (b.footprint_distance(X, Y) > reach) continue;
    if (fb[2] > b.box.max_z + g || fb[5] < b.box.min_z - g) continue;  // all joints above or below it
    if (!turned) {
      c = std::cos(yaw);
      s = std::sin(yaw);
      turned = true;
    }
    // The frame's joint bounds (a rectangle about the pelvis ground point),
    // placed and seen from the box: no overlap, no joint inside.
    if (rectangle_misses(b, X, Y, c, s, fb[0], fb[1], fb[3], fb[4], g)) continue;
    const double x0 = b.box.min_x - g, x1 = b.box.max_x + g, y0 = b.box.min_y - g, y1 = b.box.max_y + g;
    const double z0 = b.box.min_z - g, z1 = b.box.max_z + g;
    for (int j : table_->low_first) {
      const double bar = stop_at_first ? 0.0 : worst;  // a joint must beat this to matter
      const double pz = p[3 * j + 2];
      const double dz = std::min(pz - z0, z1 - pz);
      if (dz <= bar) continue;
      const double px = p[3 * j], py = p[3 * j + 1];
      const double wx = X + c * px - s * py - b.x, wy = Y + s * px + c * py - b.y;
      const double u = b.c * wx + b.s * wy;
      const double du = std::min(u - x0, x1 - u);
      if (du <= bar) continue;
      const double v = -b.s * wx + b.c * wy;
      const double d = std::min({du, std::min(v - y0, y1 - v), dz});
      if (d > worst) {
        worst = d;
        if (stop_at_first && d > 0) return d;
      }
    }
  }
  return worst;
}

}  // namespace mp::props
