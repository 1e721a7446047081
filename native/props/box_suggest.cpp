#include "props/box_suggest.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "common/error.h"
#include "props/body_tracks.h"
#include "props/solid_carving.h"
#include "props/support_levels.h"
#include "tiles/ground_path.h"

namespace mp::props {

namespace {

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

// The floor: the lowest height at which `min_count` still-foot frames lie
// within 3 cm of each other (a few feet sunk below the floor by noise do not
// make one; a take mostly spent on a box still has its floor).
double lowest_level(std::vector<double> h, int min_count) {
  std::sort(h.begin(), h.end());
  const size_t m = std::min(h.size(), static_cast<size_t>(min_count));
  for (size_t i = 0; i + m <= h.size(); ++i)
    if (h[i + m - 1] - h[i] <= 0.03) return h[i + m / 2];
  return h[h.size() / 20];
}

struct Interval {
  int first, last;
};

// Runs of frames where `pred` holds, at least `min_len` long.
template <typename P>
std::vector<Interval> runs(int first, int count, int min_len, P&& pred) {
  std::vector<Interval> out;
  int start = -1;
  for (int f = first; f <= first + count; ++f) {
    const bool on = f < first + count && pred(f);
    if (on && start < 0) start = f;
    if (!on && start >= 0) {
      if (f - start >= min_len) out.push_back({start, f - 1});
      start = -1;
    }
  }
  return out;
}

// Box of points along axes at angle `yaw`, grown by `margin`.
PropBox fit_box(const std::vector<Ground2>& pts, double yaw, double margin, double bottom, double height) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  double lo_u = 1e300, hi_u = -1e300, lo_v = 1e300, hi_v = -1e300;
  for (const Ground2& p : pts) {
    const double u = c * p.x + s * p.y, v = -s * p.x + c * p.y;
    lo_u = std::min(lo_u, u);
    hi_u = std::max(hi_u, u);
    lo_v = std::min(lo_v, v);
    hi_v = std::max(hi_v, v);
  }
  const double mu = 0.5 * (lo_u + hi_u), mv = 0.5 * (lo_v + hi_v);
  PropBox b;
  b.cx = c * mu - s * mv;
  b.cy = s * mu + c * mv;
  b.sx = hi_u - lo_u + 2 * margin;
  b.sy = hi_v - lo_v + 2 * margin;
  b.sz = height;
  b.cz = bottom + 0.5 * height;
  b.yaw = yaw;
  return b;
}

std::string fmt(const char* f, double a, double b = 0, double c = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, f, a, b, c);
  return buf;
}

// One take seen from its floor: the tracks, the take's frames [a, a + n) and the floor height.
struct TakeView {
  const BodyTracks& t;
  int a, n;
  double floor, fps;
  double lower_foot(int f) const { return std::min(t.foot_at(f, 0)[2], t.foot_at(f, 1)[2]) - floor; }
  double higher_foot(int f) const { return std::max(t.foot_at(f, 0)[2], t.foot_at(f, 1)[2]) - floor; }
};

// Floor: the low end of the still feet.
double find_floor(const BodyTracks& t, int a, int n, double fps, const std::string& src) {
  std::vector<double> still_h;
  for (int f = a; f < a + n; ++f)
    for (int s = 0; s < 2; ++s)
      if (t.is_still(f, s)) still_h.push_back(t.foot_at(f, s)[2]);
  require(!still_h.empty(), "suggest box: " + src + ": the feet are never still; no floor to measure from");
  // 0.3 s of still feet, or 5 % of them in a take mostly spent on the prop.
  const int floor_frames = std::min(static_cast<int>(0.3 * fps), static_cast<int>(0.05 * static_cast<double>(still_h.size())));
  return lowest_level(still_h, std::max(3, floor_frames));
}

// Median pelvis height over the lower foot while walking (0.9 m when the take never walks).
double walk_height(const TakeView& v) {
  std::vector<double> leg;
  for (int f = v.a; f < v.a + v.n; ++f)
    if (v.t.speed[f] > 0.5 && v.lower_foot(f) < 0.1) leg.push_back(v.t.pelvis_at(f)[2] - v.floor - v.lower_foot(f));
  return leg.empty() ? 0.9 : percentile(leg, 0.5);
}

// Raised supports: a foot still above the floor for 0.2 s or more.
std::vector<SupportFrame> find_supports(const TakeView& v, const SuggestParams& p, BoxSuggestion& out) {
  const BodyTracks& t = v.t;
  std::vector<SupportFrame> supports;
  const int min_support = std::max(2, static_cast<int>(0.2 * v.fps));
  for (int s = 0; s < 2; ++s)
    for (const Interval& r : runs(v.a, v.n, min_support, [&](int f) {
           return t.is_still(f, s) && t.foot_at(f, s)[2] - v.floor > p.raised_min;
         })) {
      const int m = (r.first + r.last) / 2;
      const double* q = t.foot_at(m, s);
      out.evidence.push_back({"raised support", r.first - v.a, r.last - v.a, q[0], q[1], q[2] - v.floor});
      for (int f = r.first; f <= r.last; ++f)
        supports.push_back({f, s, t.foot_at(f, s)[0], t.foot_at(f, s)[1], t.foot_at(f, s)[2] - v.floor});
    }
  return supports;
}

// Sitting: the pelvis still and low; its positions, heights and facings.
struct Sitting {
  std::vector<Ground2> pts;
  std::vector<double> h, yaw;
};

Sitting find_sitting(const TakeView& v, const SuggestParams& p, double walk, BoxSuggestion& out) {
  const BodyTracks& t = v.t;
  Sitting sit;
  for (const Interval& r : runs(v.a, v.n, static_cast<int>(p.sit_time * v.fps), [&](int f) {
         return t.speed[f] < 0.15 && t.pelvis_at(f)[2] - v.floor - v.lower_foot(f) < p.sit_ratio * walk;
       })) {
    const int m = (r.first + r.last) / 2;
    out.evidence.push_back({"sitting", r.first - v.a, r.last - v.a, t.pelvis_at(m)[0], t.pelvis_at(m)[1],
                            t.pelvis_at(m)[2] - v.floor});
    for (int f = r.first; f <= r.last; ++f) {
      sit.pts.push_back({t.pelvis_at(f)[0], t.pelvis_at(f)[1]});
      sit.h.push_back(t.pelvis_at(f)[2] - v.floor);
      sit.yaw.push_back(t.facing[f]);
    }
  }
  return sit;
}

struct Cross {
  int peak;
  double lower, higher, dir;
};

// Obstacle crossings: feet high while travelling, no raised support.
// supported_lift: the highest lift that stepped onto or off a raised support.
std::vector<Cross> find_crossings(const TakeView& v, const SuggestParams& p, BoxSuggestion& out, double& supported_lift) {
  const BodyTracks& t = v.t;
  const int a = v.a, n = v.n;
  std::vector<Cross> crossings;
  supported_lift = 0;
  for (const Interval& r : runs(a, n, 1, [&](int f) {
         return v.higher_foot(f) > p.lift_min && t.speed[f] > 0.4 && !t.is_still(f, 0) + !t.is_still(f, 1) >= 1;
       })) {
    bool raised = false;
    for (int f = std::max(a, r.first - static_cast<int>(v.fps)); f <= std::min(a + n - 1, r.last + static_cast<int>(v.fps)); ++f)
      for (int s = 0; s < 2; ++s)
        if (t.is_still(f, s) && t.foot_at(f, s)[2] - v.floor > p.raised_min) raised = true;
    if (raised) {
      for (int f = r.first; f <= r.last; ++f) supported_lift = std::max(supported_lift, v.higher_foot(f));
      continue;
    }
    int peak = r.first;
    for (int f = r.first; f <= r.last; ++f)
      if (v.lower_foot(f) + v.higher_foot(f) > v.lower_foot(peak) + v.higher_foot(peak)) peak = f;
    // Merge with the previous crossing when it is the other foot of the same step-over.
    if (!crossings.empty() && peak - crossings.back().peak < static_cast<int>(0.6 * v.fps)) {
      if (v.higher_foot(peak) > crossings.back().higher) crossings.back().peak = peak;
      crossings.back().higher = std::max(crossings.back().higher, v.higher_foot(peak));
      crossings.back().lower = std::max(crossings.back().lower, v.lower_foot(peak));
      continue;
    }
    crossings.push_back({peak, v.lower_foot(peak), v.higher_foot(peak), t.travel[peak]});
    out.evidence.push_back({"obstacle crossing", r.first - a, r.last - a, t.pelvis_at(peak)[0], t.pelvis_at(peak)[1],
                            v.higher_foot(peak)});
  }
  return crossings;
}

void seat_box(const Sitting& sit, const TakeView& v, const SuggestParams& p, const std::string& src, BoxSuggestion& out) {
  require(!sit.pts.empty(), "suggest box: " + src + ": no sitting found (pelvis still and low for " +
                                fmt("%.1f s)", p.sit_time));
  const double seat = std::max(0.05, percentile(sit.h, 0.5) - p.seat_below_pelvis);
  double sx = 0, sy = 0;
  for (double y : sit.yaw) {
    sx += std::cos(y);
    sy += std::sin(y);
  }
  out.box = fit_box(sit.pts, std::atan2(sy, sx), 0.25, v.floor, seat);
  out.notes = fmt("seat: %.0f sitting frames; seat top %.2f m above the floor = median pelvis height minus %.2f m; "
                  "footprint = sitting pelvis positions grown by 0.25 m, yaw = facing while seated",
                  static_cast<double>(sit.h.size()), seat, p.seat_below_pelvis);
}

void obstacle_box(const std::vector<Cross>& crossings, double supported_lift, const TakeView& v, const SuggestParams& p,
                  const std::string& src, BoxSuggestion& out) {
  if (crossings.empty() && supported_lift > 0)
    fail("suggest box: " + src + fmt(": the feet rose up to %.2f m above the floor while travelling, but every such "
                                     "lift stepped onto or off a raised support (still feet more than %.2f m up "
                                     "within 1 s): the take shows a box or step, not an obstacle; use --kind box",
                                     supported_lift, p.raised_min));
  require(!crossings.empty(), "suggest box: " + src + ": no feet lifted more than " + fmt("%.2f m", p.lift_min) +
                                  " above the floor while travelling");
  // Axis: mean crossing direction (axial mean, so back-and-forth agree).
  double c2 = 0, s2 = 0;
  for (const Cross& c : crossings) {
    c2 += std::cos(2 * c.dir);
    s2 += std::sin(2 * c.dir);
  }
  const double yaw = 0.5 * std::atan2(s2, c2);
  std::vector<Ground2> pts;
  double clear = 1e9;
  for (const Cross& c : crossings) {
    pts.push_back({v.t.pelvis_at(c.peak)[0], v.t.pelvis_at(c.peak)[1]});
    // The obstacle is at most as high as the feet that cleared it.
    clear = std::min(clear, std::max(c.lower, 0.5 * c.higher));
  }
  const double height = std::max(0.05, 0.8 * clear);
  PropBox b = fit_box(pts, yaw, 0.0, v.floor, height);
  b.sx = 0.2;  // depth along the crossing: the data does not show it
  b.sy = std::max(1.0, b.sy + 0.6);
  out.box = b;
  out.notes = fmt("obstacle: %.0f crossings; centre = pelvis over the peak of the feet; height %.2f m = 0.8 x the "
                  "lowest clearance; depth 0.2 m and width >= 1 m are guesses, the data only shows where the feet "
                  "went",
                  static_cast<double>(crossings.size()), height);
}

// The suggested box carved out of the space the motion left free
// (solid_carving.h): its largest part where no joint passed lower than
// `lowest` x its height, the top lowered to keep every joint out (a seat's
// front where the feet stood before sitting, an obstacle's ends where the
// walker passed by). Returns a sentence for the notes.
std::string carve_box(const Database& db, const std::vector<double>& world, int first, int count, double floor,
                      double lowest, BoxSuggestion& out) {
  const PropBox b = out.box;
  const double c = std::cos(b.yaw), s = std::sin(b.yaw);
  const double mu = c * b.cx + s * b.cy, mv = -s * b.cx + c * b.cy;
  const SolidTarget target{mu - 0.5 * b.sx, mv - 0.5 * b.sy, mu + 0.5 * b.sx, mv + 0.5 * b.sy, b.sz, lowest * b.sz};
  const Clearance grid = motion_clearance(db, world, first, count, b.yaw, floor, target.min_u, target.min_v,
                                          target.max_u, target.max_v);
  CarveParams cp;
  cp.max_boxes = 1;
  std::vector<Patch::Solid> solids = carve_target(grid, target, cp);
  require(!solids.empty(), "suggest box: " + db.takes[static_cast<size_t>(db.take_of(first))].source + ": the motion "
          "passes through the whole suggested " + out.kind + fmt(" box (a joint lower than %.2f m above the floor "
          "over every spot of it); give the box by hand", lowest * b.sz));
  out.worst_depth = deepest_joint(db, world, first, count, b.yaw, floor, solids);
  out.box = frame_solids(solids, b.yaw, floor);
  out.solids = solids;
  out.levels = {out.box.sz};
  return fmt("; carved to %.2f x %.2f x %.2f m where the motion left the space free", out.box.sx, out.box.sy,
             out.box.sz) + fmt(" (every joint within %.1f cm)", 100 * cp.keep_out);
}

}  // namespace

BoxSuggestion suggest_box(const Database& db, int take, const SuggestParams& p) {
  require(take >= 0 && take < static_cast<int>(db.takes.size()), "suggest box: take index out of range");
  require(p.kind == "auto" || p.kind == "seat" || p.kind == "box" || p.kind == "obstacle",
          "suggest box: kind must be auto, seat, box or obstacle, not '" + p.kind + "'");
  require(p.raised_min > 0 && p.lift_min > 0 && p.sit_ratio > 0 && p.sit_ratio < 1 && p.sit_time > 0 &&
              p.seat_below_pelvis >= 0 && p.seat_lowest >= 0 && p.seat_lowest <= 1 && p.obstacle_lowest >= 0 &&
              p.obstacle_lowest <= 1,
          "suggest box: parameters out of range");
  std::vector<double> world(static_cast<size_t>(db.frame_count()) * db.joint_count() * 3);
  forward_kinematics_all(db, true, world.data(), nullptr);
  const BodyTracks t = body_tracks(db, {}, &world);
  const Take& tk = db.takes[take];
  const std::string& src = tk.source;
  BoxSuggestion out;
  out.floor_z = find_floor(t, tk.first_frame, tk.frame_count, db.fps, src);
  const TakeView v{t, tk.first_frame, tk.frame_count, out.floor_z, db.fps};
  const double walk = walk_height(v);
  const std::vector<SupportFrame> supports = find_supports(v, p, out);
  const Sitting sit = find_sitting(v, p, walk, out);
  double supported_lift = 0;
  const std::vector<Cross> crossings = find_crossings(v, p, out, supported_lift);

  std::string kind = p.kind;
  if (kind == "auto") kind = !sit.pts.empty() ? "seat" : !supports.empty() ? "box" : !crossings.empty() ? "obstacle" : "";
  require(!kind.empty(), "suggest box: " + src +
                             ": no evidence of a prop (no raised still feet, no sitting, no feet lifted over an "
                             "obstacle); give the box by hand");
  out.kind = kind;
  if (kind == "seat") {
    seat_box(sit, v, p, src, out);
    out.notes += carve_box(db, world, v.a, v.n, v.floor, p.seat_lowest, out);
  } else if (kind == "box") {
    require(!supports.empty(), "suggest box: " + src + ": no still foot more than " + fmt("%.2f m", p.raised_min) +
                                   " above the floor");
    const LevelSolids L = solids_from_supports(db, t, world, v.a, v.n, v.floor, supports);
    out.box = L.box;
    out.solids = L.solids;
    out.levels = L.levels;
    out.worst_depth = L.worst_depth;
    out.notes = L.notes;
  } else {
    obstacle_box(crossings, supported_lift, v, p, src, out);
    out.notes += carve_box(db, world, v.a, v.n, v.floor, p.obstacle_lowest, out);
  }
  return out;
}

}  // namespace mp::props
