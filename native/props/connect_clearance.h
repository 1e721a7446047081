#pragma once
// Every joint of a played frame against a placed prop's solids
// (connect.h: bridges and the floor tile connections near a prop keep the
// whole body, not only the pelvis path, out of the prop). The body of a
// LibraryMotion frame comes from the joint-position table
// (frame_positions.h); the solids are every part's solid_boxes()
// (library/patch.h), each a box in its part's patch frame.
#include <algorithm>
#include <cstdint>
#include <memory>
#include <vector>

#include "library/patch.h"
#include "props/frame_positions.h"

namespace mp::props {

// One solid box placed in the world: patch-frame point p -> (x, y) + R(yaw) p.
struct PlacedBox {
  double x = 0, y = 0, c = 1, s = 0;  // part frame origin and cos/sin of its yaw
  Patch::Solid box;                   // in the part's patch frame [m]
  // Horizontal distance of a world point to the box footprint [m].
  double footprint_distance(double X, double Y) const;
};

class JointClearance {
 public:
  // `table`: the joint positions of the library's frames (a ConnectCache's);
  // `margin`: how far every joint must stay outside every box [m] (>= 0).
  JointClearance(std::shared_ptr<const FramePositions> table, std::vector<PlacedBox> boxes, double margin);

  // True when no joint of frame `f`, placed with its pelvis ground point at
  // world (X, Y) and heading yaw, comes within the margin of any box. Feet
  // (the lowest joints) are tested first.
  bool clear(int f, double X, double Y, double yaw) const;
  // How deep the worst joint of the placed frame lies inside the boxes grown
  // by the margin [m]; <= 0 when clear (then the value is not a distance).
  double depth(int f, double X, double Y, double yaw) const;
  // The farthest any joint of frame f lies from its pelvis ground point,
  // horizontally, and that over every frame [m].
  double reach(int f) const { return table_->reach[static_cast<size_t>(f)]; }
  double max_reach() const { return max_reach_; }
  // The farthest any joint of frame f whose height lies within the boxes'
  // heights grown by the margin (the only joints that can be inside one)
  // lies from its pelvis ground point, horizontally; 0 when none does [m].
  // A tighter bound than reach(f) for low boxes (only the legs count).
  double reach_at_box_heights(int f) const;
  double margin() const { return margin_; }
  bool empty() const { return boxes_.empty(); }

  // The joints of one frame at the boxes' heights (as reach_at_box_heights
  // picks them), in low_first order, with their reach and their bounds in
  // the pelvis ground frame: clear() needs no other joint, and the bounds
  // of these few reject far more placements than the whole body's.
  struct AtHeights {
    double reach = -1;                  // reach_at_box_heights(f); < 0: not computed
    float lo_x = 0, lo_y = 0, hi_x = 0, hi_y = 0;
    std::int32_t first = 0, count = 0;  // the joints: joint_list[first, first + count)
  };
  // Appends frame f's joints at the boxes' heights to `joint_list`.
  AtHeights at_heights(int f, std::vector<std::int32_t>& joint_list) const;
  // Same answer as clear(f, X, Y, yaw), testing only the joints of `at`
  // (at_heights(f) with the list it filled).
  bool clear(int f, double X, double Y, double yaw, const AtHeights& at, const std::int32_t* joint_list) const;
  // The same answer for box `b` alone (clear(...at...) is every box's), for
  // a placement whose pelvis ground point the caller found within the
  // joints' reach of that box; mostly without trigonometry: the cosine and
  // sine of the heading relative to the box are read from a table
  // (kTurnSteps per turn, one immutable table for every placement), every test
  // widened by the most that rounding the heading moves a joint (its
  // distance from the pelvis x the half step, + 1e-7 m), and only a frame
  // that the widened tests cannot clear is tested as clear() tests it.
  static constexpr int kTurnSteps = 4096;
  bool clear_of_box(size_t b, int f, double X, double Y, double yaw, const AtHeights& at,
                    const std::int32_t* joint_list) const;
  // The boxes' heights grown by the margin [m] (what at_heights picks by)
  // and the table the frames come from: with them, the at_heights of every
  // frame can be kept for the next placement (JointsAtHeights).
  double low_z() const { return low_z_; }
  double high_z() const { return high_z_; }
  const FramePositions& table() const { return *table_; }

 private:
  double depth_impl(int f, double X, double Y, double yaw, bool stop_at_first) const;
  // clear(...at...)'s test of one box at heading (c, s), after its reach test.
  bool box_clear(const PlacedBox& b, const float* p, double X, double Y, double c, double s, const AtHeights& at,
                 const std::int32_t* joint_list) const;
  bool box_clear_exact(const PlacedBox& b, int f, double X, double Y, double yaw, const AtHeights& at,
                       const std::int32_t* joint_list) const;
  std::shared_ptr<const FramePositions> table_;
  std::vector<PlacedBox> boxes_;
  double margin_ = 0;
  double max_reach_ = 0;
  double low_z_ = 0, high_z_ = 0;  // the boxes' heights grown by the margin [m]
  std::vector<double> box_yaw_;  // per box: atan2(s, c)
};

// at_heights of every frame of a table for one height range (the blocked
// pass reads them per tile sample): they depend on nothing else, so a
// ConnectCache keeps them for the next placement of a prop of those heights.
struct JointsAtHeights {
  const FramePositions* table = nullptr;
  double low_z = 0, high_z = 0;  // JointClearance::low_z(), high_z() they were made for
  std::vector<JointClearance::AtHeights> frames;
  std::vector<std::int32_t> joints;
  // How far from its pelvis ground point the blocked pass looks for frame f:
  // its whole reach, or less, the reach of its joints at the boxes' heights
  // (the legs', for a low box). (+1e-9 m: rounding; the test stays a bound,
  // never tighter than the joints allow.)
  double search_reach(int f) const {
    const double whole = table->reach[static_cast<size_t>(f)];
    return std::min(whole, frames[static_cast<size_t>(f)].reach + 1e-9);
  }
  size_t bytes() const { return frames.size() * sizeof(JointClearance::AtHeights) + joints.size() * 4; }
};
JointsAtHeights joints_at_heights(const JointClearance& body);

}  // namespace mp::props
