#include "props/crossings.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"

namespace mp::props {

namespace {

// Liang-Barsky clip of p + t d (t in [0, 1]) against [0, sx] x [0, sy]:
// the parameter where the segment enters and leaves, and the faces.
struct Clip {
  double t_in = 0, t_out = 1;
  int face_in = -1, face_out = -1;
  bool hit = false;
};

Clip clip_segment(Ground2 p, Ground2 d, double sx, double sy) {
  Clip c;
  // Boundaries as (denominator, numerator, face): x >= 0 (west), x <= sx
  // (east), y >= 0 (south), y <= sy (north).
  const double P[4] = {-d.x, d.x, -d.y, d.y};
  const double Q[4] = {p.x, sx - p.x, p.y, sy - p.y};
  const int face[4] = {3, 1, 0, 2};
  for (int k = 0; k < 4; ++k) {
    if (P[k] == 0.0) {
      if (Q[k] < 0) return c;  // parallel and outside
      continue;
    }
    const double t = Q[k] / P[k];
    if (P[k] < 0) {
      if (t > c.t_in) {
        c.t_in = t;
        c.face_in = face[k];
      }
    } else if (t < c.t_out) {
      c.t_out = t;
      c.face_out = face[k];
    }
  }
  c.hit = c.t_in <= c.t_out;
  return c;
}

}  // namespace

std::vector<Crossing> find_box_crossings(const Database& db, const GroundPath& path, int take, const PropBox& box) {
  require(take >= 0 && take < static_cast<int>(db.takes.size()),
          "prop crossings: take " + std::to_string(take) + " out of range (" + std::to_string(db.takes.size()) +
              " takes)");
  box.validate();
  const Take& t = db.takes[take];
  std::vector<Crossing> out;
  for (int f = t.first_frame; f + 1 < t.first_frame + t.frame_count; ++f) {
    const Ground2 a = to_box(box, path.x[f], path.y[f]);
    const Ground2 b = to_box(box, path.x[f + 1], path.y[f + 1]);
    const bool in_a = in_footprint(box, a), in_b = in_footprint(box, b);
    if (in_a == in_b) continue;
    const Clip c = clip_segment(a, {b.x - a.x, b.y - a.y}, box.sx, box.sy);
    Crossing x;
    x.entering = !in_a;
    const double u = x.entering ? c.t_in : c.t_out;
    x.face = x.entering ? c.face_in : c.face_out;
    if (x.face < 0) {
      // Numerically on the boundary already: take the nearest face.
      const Ground2 q = x.entering ? b : a;
      const double d[4] = {std::abs(q.y), std::abs(q.x - box.sx), std::abs(q.y - box.sy), std::abs(q.x)};
      x.face = static_cast<int>(std::min_element(d, d + 4) - d);
    }
    x.x = std::clamp(a.x + u * (b.x - a.x), 0.0, box.sx);
    x.y = std::clamp(a.y + u * (b.y - a.y), 0.0, box.sy);
    const double yaw = path.yaw[f] + u * mp::wrap_angle(path.yaw[f + 1] - path.yaw[f]);
    x.heading = heading_to_box(box, yaw);
    x.time = f + u;
    x.frame = u < 0.5 ? f : f + 1;
    out.push_back(x);
  }
  return out;
}

std::vector<Segment> stays_inside(const Database& db, const std::vector<Crossing>& crossings, int take,
                                  int min_frames, std::vector<RemovedSegment>& removed) {
  const Take& t = db.takes[take];
  const int last = t.first_frame + t.frame_count - 1;
  std::vector<Segment> out;
  const Crossing* open = nullptr;
  bool started_inside = !crossings.empty() && !crossings.front().entering;
  for (const Crossing& c : crossings) {
    if (c.entering) {
      open = &c;
      continue;
    }
    if (!open) {
      if (started_inside) {
        removed.push_back({take, t.first_frame, static_cast<int>(std::ceil(c.time)) - 1,
                           "the take starts inside the box: no entry before this exit"});
        started_inside = false;
      }
      continue;
    }
    Segment s;
    s.take = take;
    s.entry = *open;
    s.exit = c;
    s.first = static_cast<int>(std::ceil(open->time));
    s.end = static_cast<int>(std::ceil(c.time));
    open = nullptr;
    if (s.end - s.first < min_frames) {
      removed.push_back({take, s.first, s.end - 1,
                         "grazes the box: " + std::to_string(s.end - s.first) + " frames inside, fewer than " +
                             std::to_string(min_frames)});
      continue;
    }
    out.push_back(s);
  }
  if (open)
    removed.push_back({take, static_cast<int>(std::ceil(open->time)), last,
                       "the take ends inside the box: this entry has no exit"});
  return out;
}

}  // namespace mp::props
