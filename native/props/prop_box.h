#pragma once
// The patch box of a prop: where the prop stood in a take, in the take's
// ground frame (Blender axes: Z up, metres, yaw about +Z, 0 along +X).
//
// The box frame (the frame a prop Patch's portals and samples live in, as
// tile samples live in the tile frame, native/library/patch.h) has its origin
// at the box's minimum corner, X along the box's yaw, Y to its left, Z up
// from the box's bottom. The box covers [0, sx] x [0, sy] x [0, sz] there.
//
// Faces (Portal::face): 0 south (y = 0), 1 east (x = sx), 2 north (y = sy),
// 3 west (x = 0) — numbered like tile sides, counter-clockwise from south —
// then 4 bottom and 5 top. Entries and exits only ever lie on faces 0..3.
#include <string>

namespace mp::props {

struct PropBox {
  double cx = 0, cy = 0, cz = 0;  // centre in the take's ground frame [m]
  double sx = 0, sy = 0, sz = 0;  // extent along the box's own axes [m] [Limit: > 0, < 100]
  double yaw = 0;                 // rotation about +Z [rad]

  // Throws mp::Error naming `what` when a value is not finite or a size is
  // not in (0, 100] m.
  void validate(const std::string& what = "box") const;
  // The same box grown by `margin` on each side face (not in height).
  PropBox grown(double margin) const { return {cx, cy, cz, sx + 2 * margin, sy + 2 * margin, sz, yaw}; }
  double bottom() const { return cz - 0.5 * sz; }
  double top() const { return cz + 0.5 * sz; }
};

struct Ground2 {
  double x = 0, y = 0;
};

// Take ground frame <-> box frame (2D: the ground plane; heights are shared
// up to the box's bottom).
Ground2 to_box(const PropBox& box, double x, double y);
Ground2 from_box(const PropBox& box, double bx, double by);
double heading_to_box(const PropBox& box, double heading);
double heading_from_box(const PropBox& box, double heading);

// True when the box-frame point lies in the box's footprint grown by
// `margin` metres on every side (margin may be negative).
bool in_footprint(const PropBox& box, Ground2 b, double margin = 0.0);

// Outward unit normal of side face 0..3 in the box frame.
Ground2 face_normal(int face);

// "CX,CY,CZ,SX,SY,SZ,YAW" (yaw in degrees, as artists type it), parsed
// strictly; throws mp::Error naming `text`.
PropBox parse_box(const std::string& text);
std::string format_box(const PropBox& box);

}  // namespace mp::props
