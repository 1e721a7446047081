#include "props/box_suggest.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "build/ground_path.h"
#include "common/error.h"
#include "props/body_tracks.h"

namespace mp::props {

namespace {

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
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

// Principal direction of points (yaw of the major axis).
double principal_yaw(const std::vector<Ground2>& pts) {
  double mx = 0, my = 0;
  for (const Ground2& p : pts) {
    mx += p.x;
    my += p.y;
  }
  mx /= static_cast<double>(pts.size());
  my /= static_cast<double>(pts.size());
  double sxx = 0, syy = 0, sxy = 0;
  for (const Ground2& p : pts) {
    sxx += (p.x - mx) * (p.x - mx);
    syy += (p.y - my) * (p.y - my);
    sxy += (p.x - mx) * (p.y - my);
  }
  return 0.5 * std::atan2(2 * sxy, sxx - syy);
}

std::string fmt(const char* f, double a, double b = 0, double c = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, f, a, b, c);
  return buf;
}

}  // namespace

BoxSuggestion suggest_box(const Database& db, int take, const SuggestParams& p) {
  require(take >= 0 && take < static_cast<int>(db.takes.size()), "suggest box: take index out of range");
  require(p.kind == "auto" || p.kind == "seat" || p.kind == "box" || p.kind == "obstacle",
          "suggest box: kind must be auto, seat, box or obstacle, not '" + p.kind + "'");
  require(p.raised_min > 0 && p.lift_min > 0 && p.sit_ratio > 0 && p.sit_ratio < 1 && p.sit_time > 0 &&
              p.seat_below_pelvis >= 0,
          "suggest box: parameters out of range");
  const BodyTracks t = body_tracks(db);
  const Take& tk = db.takes[take];
  const int a = tk.first_frame, n = tk.frame_count;
  const std::string& src = tk.source;

  // Floor: the low end of the still feet.
  std::vector<double> still_h, leg;
  for (int f = a; f < a + n; ++f)
    for (int s = 0; s < 2; ++s)
      if (t.is_still(f, s)) still_h.push_back(t.foot_at(f, s)[2]);
  require(!still_h.empty(), "suggest box: " + src + ": the feet are never still; no floor to measure from");
  BoxSuggestion out;
  out.floor_z = percentile(still_h, 0.05);
  const double floor = out.floor_z;
  auto lower_foot = [&](int f) { return std::min(t.foot_at(f, 0)[2], t.foot_at(f, 1)[2]) - floor; };
  auto higher_foot = [&](int f) { return std::max(t.foot_at(f, 0)[2], t.foot_at(f, 1)[2]) - floor; };
  for (int f = a; f < a + n; ++f)
    if (t.speed[f] > 0.5 && lower_foot(f) < 0.1) leg.push_back(t.pelvis_at(f)[2] - floor - lower_foot(f));
  const double walk_height = leg.empty() ? 0.9 : percentile(leg, 0.5);

  // Raised supports.
  std::vector<Ground2> support_pts;
  std::vector<double> support_h;
  const int min_support = std::max(2, static_cast<int>(0.2 * db.fps));
  for (int s = 0; s < 2; ++s)
    for (const Interval& r : runs(a, n, min_support, [&](int f) {
           return t.is_still(f, s) && t.foot_at(f, s)[2] - floor > p.raised_min;
         })) {
      const int m = (r.first + r.last) / 2;
      const double* q = t.foot_at(m, s);
      out.evidence.push_back({"raised support", r.first - a, r.last - a, q[0], q[1], q[2] - floor});
      for (int f = r.first; f <= r.last; ++f) {
        support_pts.push_back({t.foot_at(f, s)[0], t.foot_at(f, s)[1]});
        support_h.push_back(t.foot_at(f, s)[2] - floor);
      }
    }
  // Sitting.
  std::vector<Ground2> sit_pts;
  std::vector<double> sit_h, sit_yaw;
  for (const Interval& r : runs(a, n, static_cast<int>(p.sit_time * db.fps), [&](int f) {
         return t.speed[f] < 0.15 && t.pelvis_at(f)[2] - floor - lower_foot(f) < p.sit_ratio * walk_height;
       })) {
    const int m = (r.first + r.last) / 2;
    out.evidence.push_back({"sitting", r.first - a, r.last - a, t.pelvis_at(m)[0], t.pelvis_at(m)[1],
                            t.pelvis_at(m)[2] - floor});
    for (int f = r.first; f <= r.last; ++f) {
      sit_pts.push_back({t.pelvis_at(f)[0], t.pelvis_at(f)[1]});
      sit_h.push_back(t.pelvis_at(f)[2] - floor);
      sit_yaw.push_back(t.facing[f]);
    }
  }
  // Obstacle crossings: feet high while travelling, no raised support.
  struct Cross {
    int peak;
    double lower, higher, dir;
  };
  std::vector<Cross> crossings;
  for (const Interval& r : runs(a, n, 1, [&](int f) {
         return higher_foot(f) > p.lift_min && t.speed[f] > 0.4 && !t.is_still(f, 0) + !t.is_still(f, 1) >= 1;
       })) {
    bool raised = false;
    for (int f = std::max(a, r.first - static_cast<int>(db.fps)); f <= std::min(a + n - 1, r.last + static_cast<int>(db.fps)); ++f)
      for (int s = 0; s < 2; ++s)
        if (t.is_still(f, s) && t.foot_at(f, s)[2] - floor > p.raised_min) raised = true;
    if (raised) continue;
    int peak = r.first;
    for (int f = r.first; f <= r.last; ++f)
      if (lower_foot(f) + higher_foot(f) > lower_foot(peak) + higher_foot(peak)) peak = f;
    // Merge with the previous crossing when it is the other foot of the same step-over.
    if (!crossings.empty() && peak - crossings.back().peak < static_cast<int>(0.6 * db.fps)) {
      if (higher_foot(peak) > crossings.back().higher) crossings.back().peak = peak;
      crossings.back().higher = std::max(crossings.back().higher, higher_foot(peak));
      crossings.back().lower = std::max(crossings.back().lower, lower_foot(peak));
      continue;
    }
    crossings.push_back({peak, lower_foot(peak), higher_foot(peak), t.travel[peak]});
    out.evidence.push_back({"obstacle crossing", r.first - a, r.last - a, t.pelvis_at(peak)[0], t.pelvis_at(peak)[1],
                            higher_foot(peak)});
  }

  std::string kind = p.kind;
  if (kind == "auto") kind = !sit_pts.empty() ? "seat" : !support_pts.empty() ? "box" : !crossings.empty() ? "obstacle" : "";
  require(!kind.empty(), "suggest box: " + src +
                             ": no evidence of a prop (no raised still feet, no sitting, no feet lifted over an "
                             "obstacle); give the box by hand");
  out.kind = kind;
  if (kind == "seat") {
    require(!sit_pts.empty(), "suggest box: " + src + ": no sitting found (pelvis still and low for " +
                                  fmt("%.1f s)", p.sit_time));
    const double seat = std::max(0.05, percentile(sit_h, 0.5) - p.seat_below_pelvis);
    double sx = 0, sy = 0;
    for (double y : sit_yaw) {
      sx += std::cos(y);
      sy += std::sin(y);
    }
    out.box = fit_box(sit_pts, std::atan2(sy, sx), 0.25, floor, seat);
    out.notes = fmt("seat: %.0f sitting frames; seat top %.2f m above the floor = median pelvis height minus %.2f m; "
                    "footprint = sitting pelvis positions grown by 0.25 m, yaw = facing while seated",
                    static_cast<double>(sit_h.size()), seat, p.seat_below_pelvis);
  } else if (kind == "box") {
    require(!support_pts.empty(), "suggest box: " + src + ": no still foot more than " + fmt("%.2f m", p.raised_min) +
                                      " above the floor");
    // The top: the most common support height (5 cm bins), then the supports at it.
    std::vector<int> bins(200, 0);
    for (double h : support_h) ++bins[std::min<size_t>(199, static_cast<size_t>(h / 0.05))];
    const size_t mode = static_cast<size_t>(std::max_element(bins.begin(), bins.end()) - bins.begin());
    std::vector<Ground2> top_pts;
    std::vector<double> top_h;
    for (size_t i = 0; i < support_h.size(); ++i)
      if (std::abs(support_h[i] - (static_cast<double>(mode) + 0.5) * 0.05) <= 0.1) {
        top_pts.push_back(support_pts[i]);
        top_h.push_back(support_h[i]);
      }
    // Keep the densest place: supports at the same height elsewhere in the
    // take belong to another part of the equipment.
    size_t seed = 0, best = 0;
    for (size_t i = 0; i < top_pts.size(); ++i) {
      size_t c = 0;
      for (const Ground2& q : top_pts) c += std::hypot(q.x - top_pts[i].x, q.y - top_pts[i].y) < 0.75;
      if (c > best) {
        best = c;
        seed = i;
      }
    }
    std::vector<Ground2> near_pts;
    std::vector<double> near_h;
    for (size_t i = 0; i < top_pts.size(); ++i)
      if (std::hypot(top_pts[i].x - top_pts[seed].x, top_pts[i].y - top_pts[seed].y) < 1.0) {
        near_pts.push_back(top_pts[i]);
        near_h.push_back(top_h[i]);
      }
    const size_t elsewhere = top_pts.size() - near_pts.size();
    top_pts.swap(near_pts);
    top_h.swap(near_h);
    const double top = percentile(top_h, 0.5);
    out.box = fit_box(top_pts, principal_yaw(top_pts), 0.15, floor, top);
    out.notes = fmt("box: top %.2f m above the floor (median of %.0f still-foot frames at the most common raised "
                    "height); footprint = those feet grown by 0.15 m along their principal axis",
                    top, static_cast<double>(top_h.size()));
    if (elsewhere)
      out.notes += "; " + std::to_string(elsewhere) + " support frames at that height more than 1 m away were left out";
  } else {
    require(!crossings.empty(), "suggest box: " + src + ": no feet lifted more than " + fmt("%.2f m", p.lift_min) +
                                    " while travelling");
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
      pts.push_back({t.pelvis_at(c.peak)[0], t.pelvis_at(c.peak)[1]});
      // The obstacle is at most as high as the feet that cleared it.
      clear = std::min(clear, std::max(c.lower, 0.5 * c.higher));
    }
    const double height = std::max(0.05, 0.8 * clear);
    PropBox b = fit_box(pts, yaw, 0.0, floor, height);
    b.sx = 0.2;  // depth along the crossing: the data does not show it
    b.sy = std::max(1.0, b.sy + 0.6);
    out.box = b;
    out.notes = fmt("obstacle: %.0f crossings; centre = pelvis over the peak of the feet; height %.2f m = 0.8 x the "
                    "lowest clearance; depth 0.2 m and width >= 1 m are guesses, the data only shows where the feet "
                    "went",
                    static_cast<double>(crossings.size()), height);
  }
  return out;
}

}  // namespace mp::props
