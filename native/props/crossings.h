#pragma once
// Where a take's pelvis ground path crosses the side faces of a patch box
// (docs/technique.md "Prop patches"): the box's footprint is extruded to a
// vertical prism, so a path that passes above a low obstacle still crosses
// its side faces. Between frames f and f + 1 the crossing point is the
// exact intersection of the straight path segment with the footprint
// boundary; the face is the one that point lies on.
#include <string>
#include <vector>

#include "motion/database.h"
#include "props/prop_box.h"
#include "tiles/ground_path.h"

namespace mp::props {

struct Crossing {
  bool entering = true;  // into the box (an entry) or out of it (an exit)
  int face = -1;         // side face 0..3 (prop_box.h)
  double x = 0, y = 0;   // box frame [m], on the face
  double heading = 0;    // pelvis heading in the box frame [rad], (-pi, pi]
  double time = 0;       // fractional source frame of the crossing
  int frame = -1;        // source frame nearest the crossing (the portal's pose)
};

// One stay inside the box: from an entry to the next exit of the same take.
struct Segment {
  int take = -1;
  Crossing entry, exit;
  int first = 0;  // first played source frame: the first frame inside
  int end = 0;    // first frame outside again (not played)
};

struct RemovedSegment {
  int take = -1;
  int first = 0, last = 0;  // source frames
  std::string reason;
};

// All crossings of take `take` with `box`, in time order.
std::vector<Crossing> find_box_crossings(const Database& db, const GroundPath& path, int take, const PropBox& box);

// Pair every entry with the next exit. Stays that cannot be completed (the
// take starts or ends inside the box) or are shorter than `min_frames`
// frames go to `removed` with the reason.
std::vector<Segment> stays_inside(const Database& db, const std::vector<Crossing>& crossings, int take,
                                  int min_frames, std::vector<RemovedSegment>& removed);

}  // namespace mp::props
