#include "props/support_levels.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>

#include "common/error.h"

namespace mp::props {

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const size_t k = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

// The supports of the prop: the largest group linked by steps shorter than
// `link` in the plane (still feet on other equipment of a playground are
// left out).
std::vector<SupportFrame> largest_group(const std::vector<SupportFrame>& s, double link, int& left_out) {
  const size_t n = s.size();
  std::vector<size_t> parent(n);
  std::iota(parent.begin(), parent.end(), size_t{0});
  auto root = [&](size_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  // Sorted by x, only neighbours within `link` in x are compared.
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t{0});
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return s[a].x < s[b].x; });
  for (size_t a = 0; a < n; ++a)
    for (size_t b = a + 1; b < n && s[order[b]].x - s[order[a]].x < link; ++b)
      if (std::hypot(s[order[b]].x - s[order[a]].x, s[order[b]].y - s[order[a]].y) < link)
        parent[root(order[a])] = root(order[b]);
  std::vector<size_t> size(n, 0);
  for (size_t i = 0; i < n; ++i) ++size[root(i)];
  const size_t best = static_cast<size_t>(std::max_element(size.begin(), size.end()) - size.begin());
  std::vector<SupportFrame> out;
  for (size_t i = 0; i < n; ++i)
    if (root(i) == best) out.push_back(s[i]);
  left_out = static_cast<int>(n - out.size());
  return out;
}

// Support levels: heights sorted and split where consecutive ones differ
// by more than `gap`; levels with fewer than `min_frames` frames dropped.
// Returns each level's median height and, per support, its level (-1 dropped).
std::vector<double> find_levels(const std::vector<SupportFrame>& s, double gap, int min_frames, std::vector<int>& level) {
  std::vector<size_t> order(s.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return s[a].height < s[b].height; });
  std::vector<double> tops;
  level.assign(s.size(), -1);
  size_t start = 0;
  for (size_t k = 1; k <= order.size(); ++k) {
    if (k < order.size() && s[order[k]].height - s[order[k - 1]].height <= gap) continue;
    if (static_cast<int>(k - start) >= min_frames) {
      std::vector<double> h;
      for (size_t i = start; i < k; ++i) {
        h.push_back(s[order[i]].height);
        level[order[i]] = static_cast<int>(tops.size());
      }
      tops.push_back(median(h));
    }
    start = k;
  }
  return tops;
}

// Direction of travel over the prop: for every visit (supports less than
// `gap` apart in time, widened by half a second each way) the principal
// axis of the pelvis path, weighted by its length; the axial mean of all
// visits (so crossings back and forth agree). Falls back to the supports'
// own principal axis when the pelvis hardly moves.
double travel_yaw(const BodyTracks& t, const std::vector<SupportFrame>& s, int first, int count, double gap_s,
                  int& visits) {
  std::vector<int> frames;
  for (const SupportFrame& q : s) frames.push_back(q.frame);
  std::sort(frames.begin(), frames.end());
  const int gap = std::max(1, static_cast<int>(gap_s * t.fps)), widen = static_cast<int>(0.5 * t.fps);
  double c2 = 0, s2 = 0;
  visits = 0;
  auto add_axis = [&](const std::vector<Ground2>& pts, double weight) {
    double mx = 0, my = 0;
    for (const Ground2& p : pts) mx += p.x, my += p.y;
    mx /= static_cast<double>(pts.size());
    my /= static_cast<double>(pts.size());
    double sxx = 0, syy = 0, sxy = 0;
    for (const Ground2& p : pts) {
      sxx += (p.x - mx) * (p.x - mx);
      syy += (p.y - my) * (p.y - my);
      sxy += (p.x - mx) * (p.y - my);
    }
    const double a = std::atan2(2 * sxy, sxx - syy);  // twice the major axis' angle
    c2 += weight * std::cos(a);
    s2 += weight * std::sin(a);
  };
  for (size_t i = 0; i < frames.size();) {
    size_t j = i;
    while (j + 1 < frames.size() && frames[j + 1] - frames[j] <= gap) ++j;
    const int a = std::max(first, frames[i] - widen), b = std::min(first + count - 1, frames[j] + widen);
    std::vector<Ground2> pts;
    double length = 0;
    for (int f = a; f <= b; ++f) {
      pts.push_back({t.pelvis_at(f)[0], t.pelvis_at(f)[1]});
      if (f > a) length += std::hypot(t.pelvis_at(f)[0] - t.pelvis_at(f - 1)[0], t.pelvis_at(f)[1] - t.pelvis_at(f - 1)[1]);
    }
    if (length > 0.3) {
      add_axis(pts, length);
      ++visits;
    }
    i = j + 1;
  }
  if (visits == 0) {
    std::vector<Ground2> pts;
    for (const SupportFrame& q : s) pts.push_back({q.x, q.y});
    add_axis(pts, 1.0);
  }
  return 0.5 * std::atan2(s2, c2);
}

// World point -> (u, v) along / across `yaw`.
Ground2 to_uv(double yaw, double x, double y) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  return {c * x + s * y, -s * x + c * y};
}

// Where the feet stood on one level (their lowest joints) and its height:
// shrinking never cuts into it, as that would take the level away from
// the feet it was made for.
struct Core {
  double min_u = 1e30, max_u = -1e30, min_v = 1e30, max_v = -1e30, top = 0;
};

std::vector<Core> level_cores(const std::vector<SupportFrame>& s, const std::vector<int>& level,
                              const std::vector<double>& tops, double yaw) {
  std::vector<Core> out(tops.size());
  for (size_t k = 0; k < tops.size(); ++k) out[k].top = tops[k] - 0.03;  // feet sink a little into a top
  for (size_t i = 0; i < s.size(); ++i) {
    if (level[i] < 0) continue;
    Core& c = out[static_cast<size_t>(level[i])];
    const Ground2 p = to_uv(yaw, s[i].x, s[i].y);
    c.min_u = std::min(c.min_u, p.x), c.max_u = std::max(c.max_u, p.x);
    c.min_v = std::min(c.min_v, p.y), c.max_v = std::max(c.max_v, p.y);
  }
  return out;
}

// One box per level, from the floor to the level's top, over every joint
// of the still feet on that level and every higher one (a higher level
// stands on the lower ones).
std::vector<Patch::Solid> level_boxes(const Database& db, const BodyTracks& t, const std::vector<double>& world,
                                      const std::vector<SupportFrame>& s, const std::vector<int>& level,
                                      const std::vector<double>& tops, double yaw, double margin) {
  const int J = db.joint_count();
  std::vector<Patch::Solid> out;
  for (size_t k = 0; k < tops.size(); ++k) {
    Patch::Solid b{1e30f, 1e30f, 0.0f, -1e30f, -1e30f, static_cast<float>(tops[k])};
    for (size_t i = 0; i < s.size(); ++i) {
      if (level[i] < static_cast<int>(k)) continue;
      for (int j : t.foot_joints[s[i].side]) {
        const double* w = &world[(static_cast<size_t>(s[i].frame) * J + j) * 3];
        const Ground2 p = to_uv(yaw, w[0], w[1]);
        b.min_x = std::min(b.min_x, static_cast<float>(p.x - margin));
        b.max_x = std::max(b.max_x, static_cast<float>(p.x + margin));
        b.min_y = std::min(b.min_y, static_cast<float>(p.y - margin));
        b.max_y = std::max(b.max_y, static_cast<float>(p.y + margin));
      }
    }
    out.push_back(b);
  }
  return out;
}

// The face of `b` to move onto a point inside it so that the box loses the
// least volume (0..3 = -u, +u, -v, +v, 4 = top): a foot sunk a little into
// a top lowers the top a little; a knee passing a corner trims a side
// rather than the whole level. Faces may not cut into the level's core;
// -1 when every face would (the point stays inside and is reported).
int cheapest_face(const Patch::Solid& b, const Core& core, double u, double v, double z) {
  const double su = b.max_x - b.min_x, sv = b.max_y - b.min_y, sz = b.max_z - b.min_z;
  const double lost[5] = {(u - b.min_x) * sv * sz, (b.max_x - u) * sv * sz, (v - b.min_y) * su * sz,
                          (b.max_y - v) * su * sz, (b.max_z - z) * su * sv};
  const bool allowed[5] = {u <= core.min_u, u >= core.max_u, v <= core.min_v, v >= core.max_v, z >= core.top};
  int best = -1;
  for (int k = 0; k < 5; ++k)
    if (allowed[k] && (best < 0 || lost[k] < lost[best])) best = k;
  return best;
}

// Moves face k of `b` onto the point.
void move_face(Patch::Solid& b, int k, double u, double v, double z) {
  if (k == 0) b.min_x = static_cast<float>(u);
  if (k == 1) b.max_x = static_cast<float>(u);
  if (k == 2) b.min_y = static_cast<float>(v);
  if (k == 3) b.max_y = static_cast<float>(v);
  if (k == 4) b.max_z = static_cast<float>(z);
}

// Every body joint (body_joints) of every frame of the take in (u, v,
// height above the floor).
std::vector<double> take_points(const Database& db, const std::vector<double>& world, int first, int count,
                                double yaw, double floor) {
  const int J = db.joint_count();
  const std::vector<char> body = body_joints(db.skeleton);
  std::vector<double> out;
  out.reserve(static_cast<size_t>(count) * J * 3);
  for (int f = 0; f < count; ++f)
    for (int j = 0; j < J; ++j) {
      if (!body[j]) continue;
      const double* w = &world[(static_cast<size_t>(first + f) * J + j) * 3];
      const Ground2 p = to_uv(yaw, w[0], w[1]);
      out.insert(out.end(), {p.x, p.y, w[2] - floor});
    }
  return out;
}

// Shrink the boxes until no point is deeper than `keep_out` inside one:
// repeatedly the deepest point moves the face that costs the least volume
// without cutting into the level's core (points that cannot be moved out
// stay: non-solid equipment, legs through its rungs). Boxes thinner than
// 5 cm are dropped. Returns the faces moved.
int shrink_to_motion(std::vector<Patch::Solid>& boxes, std::vector<Core> cores, const std::vector<double>& pts,
                     double keep_out) {
  struct Inside {
    double depth;
    size_t box, point;
  };
  int steps = 0;
  std::vector<std::vector<char>> stuck(boxes.size(), std::vector<char>(pts.size() / 3, 0));
  for (bool moved = true; moved && steps < 2000;) {
    // Every point too deep, deepest first; the first that can be moved out
    // moves a face (points no face may move for are marked and skipped).
    std::vector<Inside> inside;
    for (size_t b = 0; b < boxes.size(); ++b)
      for (size_t i = 0; i < pts.size(); i += 3) {
        const double d = depth_in(boxes[b], pts[i], pts[i + 1], pts[i + 2]);
        if (d > keep_out && !stuck[b][i / 3]) inside.push_back({d, b, i});
      }
    std::sort(inside.begin(), inside.end(), [](const Inside& x, const Inside& y) { return x.depth > y.depth; });
    moved = false;
    for (const Inside& q : inside) {
      const double* pt = &pts[q.point];
      const int face = cheapest_face(boxes[q.box], cores[q.box], pt[0], pt[1], pt[2]);
      if (face < 0) {
        stuck[q.box][q.point / 3] = 1;
        continue;
      }
      move_face(boxes[q.box], face, pt[0], pt[1], pt[2]);
      ++steps;
      moved = true;
      const Patch::Solid& s = boxes[q.box];
      if (s.max_x - s.min_x < 0.05f || s.max_y - s.min_y < 0.05f || s.max_z < 0.05f) {
        boxes.erase(boxes.begin() + static_cast<long>(q.box));
        cores.erase(cores.begin() + static_cast<long>(q.box));
        stuck.erase(stuck.begin() + static_cast<long>(q.box));
      }
      break;
    }
  }
  return steps;
}

std::string describe(const LevelSolids& r, double yaw_deg, double keep_out) {
  char buf[512];
  std::string s = "box: " + std::to_string(r.levels.size()) + " support level(s) at";
  for (double h : r.levels) {
    std::snprintf(buf, sizeof buf, " %.2f", h);
    s += buf;
  }
  std::snprintf(buf, sizeof buf,
                " m (still feet above the floor, clustered by height), one solid each from the floor to its top over "
                "the feet on it and on higher levels, grown by the foot margin; yaw %.1f deg = direction of travel "
                "averaged over %d crossing(s); %d face move(s) to keep the take's joints out",
                yaw_deg, r.crossings, r.shrink_steps);
  s += buf;
  if (r.worst_depth > keep_out)
    std::snprintf(buf, sizeof buf,
                  "; WARNING: joints still go %.1f cm into the solids where the feet stood (legs through the "
                  "prop: it is not a solid box; check or give the box by hand)",
                  100 * r.worst_depth);
  else
    std::snprintf(buf, sizeof buf, ", every joint within %.1f cm", 100 * keep_out);
  s += buf;
  if (r.left_out) s += "; " + std::to_string(r.left_out) + " support frames more than 1 m from the prop were left out";
  return s;
}

}  // namespace

double depth_in(const Patch::Solid& b, double x, double y, double z) {
  // No bottom face: the solid stands on the floor, so a point below its
  // bottom (a foot sunk into the floor under it) is inside it too.
  return std::min({x - b.min_x, b.max_x - x, y - b.min_y, b.max_y - y, b.max_z - z});
}

LevelSolids solids_from_supports(const Database& db, const BodyTracks& t, const std::vector<double>& world, int first,
                                 int count, double floor, const std::vector<SupportFrame>& supports,
                                 const LevelParams& p) {
  require(!supports.empty(), "suggest box: no still feet above the floor");
  LevelSolids out;
  const std::vector<SupportFrame> s = largest_group(supports, p.link, out.left_out);
  std::vector<int> level;
  const int min_frames = std::max(2, static_cast<int>(p.min_level_time * db.fps));
  out.levels = find_levels(s, p.level_gap, min_frames, level);
  require(!out.levels.empty(), "suggest box: still feet above the floor, but no height held for " +
                                   std::to_string(p.min_level_time) + " s: no support level");
  const double yaw = travel_yaw(t, s, first, count, p.visit_gap, out.crossings);
  std::vector<Patch::Solid> boxes = level_boxes(db, t, world, s, level, out.levels, yaw, p.foot_margin);
  const std::vector<double> pts = take_points(db, world, first, count, yaw, floor);
  out.shrink_steps = shrink_to_motion(boxes, level_cores(s, level, out.levels, yaw), pts, p.keep_out);
  require(!boxes.empty(), "suggest box: the motion passes through every box the feet suggest; give the box by hand");
  // Bounding box, and the solids in its frame (origin at its min corner).
  Patch::Solid all = boxes.front();
  for (const Patch::Solid& b : boxes) {
    all.min_x = std::min(all.min_x, b.min_x), all.min_y = std::min(all.min_y, b.min_y);
    all.max_x = std::max(all.max_x, b.max_x), all.max_y = std::max(all.max_y, b.max_y);
    all.max_z = std::max(all.max_z, b.max_z);
  }
  out.levels.clear();
  for (Patch::Solid b : boxes) {
    out.levels.push_back(b.max_z);
    b.min_x -= all.min_x, b.max_x -= all.min_x, b.min_y -= all.min_y, b.max_y -= all.min_y;
    out.solids.push_back(b);
  }
  const double mu = 0.5 * (all.min_x + all.max_x), mv = 0.5 * (all.min_y + all.max_y);
  const double c = std::cos(yaw), sn = std::sin(yaw);
  out.box = {c * mu - sn * mv, sn * mu + c * mv, floor + 0.5 * all.max_z, all.max_x - all.min_x,
             all.max_y - all.min_y, all.max_z, yaw};
  double worst = 0;
  for (Patch::Solid b : boxes)
    for (size_t i = 0; i < pts.size(); i += 3) worst = std::max(worst, depth_in(b, pts[i], pts[i + 1], pts[i + 2]));
  out.worst_depth = worst;
  out.notes = describe(out, yaw * 180.0 / 3.14159265358979323846, p.keep_out);
  return out;
}

}  // namespace mp::props
