#include "props/support_levels.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>

#include "common/error.h"
#include "props/solid_carving.h"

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

// Every joint of a still foot on the prop, in (u, v), with its support's level.
struct FootPoint {
  double u, v;
  int level;
};

std::vector<FootPoint> foot_points(const Database& db, const BodyTracks& t, const std::vector<double>& world,
                                   const std::vector<SupportFrame>& s, const std::vector<int>& level, double yaw) {
  const int J = db.joint_count();
  std::vector<FootPoint> out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (level[i] < 0) continue;
    for (int j : t.foot_joints[s[i].side]) {
      const double* w = &world[(static_cast<size_t>(s[i].frame) * J + j) * 3];
      const Ground2 p = to_uv(yaw, w[0], w[1]);
      out.push_back({p.x, p.y, level[i]});
    }
  }
  return out;
}

// Grows a mask (nu x nv) by `r` cells in u and v (separably).
std::vector<char> dilate(const std::vector<char>& m, int nu, int nv, int r) {
  std::vector<char> a(m.size(), 0), b(m.size(), 0);
  for (int iv = 0; iv < nv; ++iv)
    for (int iu = 0; iu < nu; ++iu)
      if (m[static_cast<size_t>(iv) * nu + iu])
        for (int k = std::max(0, iu - r); k <= std::min(nu - 1, iu + r); ++k) a[static_cast<size_t>(iv) * nu + k] = 1;
  for (int iv = 0; iv < nv; ++iv)
    for (int iu = 0; iu < nu; ++iu)
      if (a[static_cast<size_t>(iv) * nu + iu])
        for (int k = std::max(0, iv - r); k <= std::min(nv - 1, iv + r); ++k) b[static_cast<size_t>(k) * nu + iu] = 1;
  return b;
}

// Connected groups (4-neighbours) of set cells; -1 elsewhere.
std::vector<int> label_groups(const std::vector<char>& m, int nu, int nv, int& groups) {
  std::vector<int> label(m.size(), -1), queue;
  groups = 0;
  for (size_t start = 0; start < m.size(); ++start) {
    if (!m[start] || label[start] >= 0) continue;
    label[start] = groups;
    queue.assign(1, static_cast<int>(start));
    while (!queue.empty()) {
      const int c = queue.back();
      queue.pop_back();
      const int iu = c % nu, iv = c / nu;
      const int next[4][2] = {{iu - 1, iv}, {iu + 1, iv}, {iu, iv - 1}, {iu, iv + 1}};
      for (const auto& q : next) {
        if (q[0] < 0 || q[1] < 0 || q[0] >= nu || q[1] >= nv) continue;
        const size_t k = static_cast<size_t>(q[1]) * nu + q[0];
        if (m[k] && label[k] < 0) label[k] = groups, queue.push_back(static_cast<int>(k));
      }
    }
    ++groups;
  }
  return label;
}

// Per level, the ground under the still feet on it and on higher levels
// (a higher level stands on the lower ones): every foot joint grown by the
// foot margin, in groups of footprints closer than `fill_gap`; each group's
// bounding rectangle is a target at the level's height (a top between two
// footsteps is still the top). Feet sink a little into a top: the top may
// come down 3 cm where the motion asks for it, no more.
std::vector<SolidTarget> level_targets(const std::vector<FootPoint>& feet, const std::vector<double>& tops,
                                       const Clearance& g, const LevelParams& p) {
  const int r = static_cast<int>(std::ceil(p.foot_margin / g.cell)), gap = static_cast<int>(std::ceil(0.5 * p.fill_gap / g.cell));
  std::vector<SolidTarget> out;
  for (size_t k = 0; k < tops.size(); ++k) {
    std::vector<char> m(static_cast<size_t>(g.nu) * g.nv, 0);
    for (const FootPoint& f : feet)
      if (f.level >= static_cast<int>(k)) m[static_cast<size_t>(g.iv_of(f.v)) * g.nu + g.iu_of(f.u)] = 1;
    m = dilate(m, g.nu, g.nv, r);
    int groups = 0;
    const std::vector<int> label = label_groups(dilate(m, g.nu, g.nv, gap), g.nu, g.nv, groups);
    std::vector<SolidTarget> mine(static_cast<size_t>(groups), SolidTarget{1e30, 1e30, -1e30, -1e30, tops[k], tops[k] - 0.03});
    for (int iv = 0; iv < g.nv; ++iv)
      for (int iu = 0; iu < g.nu; ++iu) {
        const size_t c = static_cast<size_t>(iv) * g.nu + iu;
        if (!m[c]) continue;
        SolidTarget& t = mine[static_cast<size_t>(label[c])];
        t.min_u = std::min(t.min_u, g.u_of(iu)), t.max_u = std::max(t.max_u, g.u_of(iu + 1) - 1e-9);
        t.min_v = std::min(t.min_v, g.v_of(iv)), t.max_v = std::max(t.max_v, g.v_of(iv + 1) - 1e-9);
      }
    for (const SolidTarget& t : mine)
      if (t.max_u >= t.min_u) out.push_back(t);
  }
  return out;
}

// A level's boxes; when the body passed below the feet everywhere they
// stood (feet pressed against bars or a wall, not a top), the largest
// volume the motion leaves room for under them (tops tried every 5 cm
// down to 0.2 m), each such level counted in `lowered` (the notes warn).
std::vector<Patch::Solid> carve_level(const Clearance& grid, SolidTarget target, const CarveParams& cp, int& lowered) {
  std::vector<Patch::Solid> boxes = carve_target(grid, target, cp);
  if (!boxes.empty()) return boxes;
  double best = 0;
  for (double top = target.top - 0.05; top >= 0.2; top -= 0.05) {
    target.top = top;
    target.lowest_top = top - 0.03;
    std::vector<Patch::Solid> lower = carve_target(grid, target, cp);
    double volume = 0;
    for (const Patch::Solid& b : lower) volume += (b.max_x - b.min_x) * (b.max_y - b.min_y) * b.max_z;
    if (volume > best) best = volume, boxes = lower;
  }
  if (!boxes.empty()) ++lowered;
  return boxes;
}

// Support frames whose foot stands on a solid's top (over it, within 3 cm of its height).
int standing_frames(const std::vector<SupportFrame>& s, const std::vector<Patch::Solid>& solids, double yaw) {
  int n = 0;
  for (const SupportFrame& q : s) {
    const Ground2 p = to_uv(yaw, q.x, q.y);
    for (const Patch::Solid& b : solids)
      if (p.x >= b.min_x - 0.02 && p.x <= b.max_x + 0.02 && p.y >= b.min_y - 0.02 && p.y <= b.max_y + 0.02 &&
          std::abs(q.height - b.max_z) <= 0.03) {
        ++n;
        break;
      }
  }
  return n;
}

std::string describe(const LevelSolids& r, double yaw_deg, double keep_out) {
  char buf[640];
  std::string s = "box: " + std::to_string(r.levels.size()) + " solid(s), tops at";
  for (double h : r.levels) {
    std::snprintf(buf, sizeof buf, " %.2f", h);
    s += buf;
  }
  std::snprintf(buf, sizeof buf,
                " m: %d support level(s) (still feet above the floor, clustered by height), each filling the ground "
                "under the feet on it and on higher levels up to its top, split around the space the body passed "
                "through (every joint within %.1f cm); yaw %.1f deg = direction of travel averaged over %d "
                "crossing(s); %d of %d still-foot frames stand on a solid's top",
                r.support_levels, 100 * keep_out, yaw_deg, r.crossings, r.standing, r.support_frames);
  s += buf;
  if (r.lowered)
    s += "; " + std::to_string(r.lowered) + " level(s) lowered below the feet: the body passed below where they "
         "stood";
  if (r.standing < r.support_frames / 2)
    s += "; WARNING: most still feet are not over a top (the body passed below where they stood: bars, rungs or a "
         "wall, not a solid box; check or give the box by hand)";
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
  const std::vector<double> tops = find_levels(s, p.level_gap, min_frames, level);
  require(!tops.empty(), "suggest box: still feet above the floor, but no height held for " +
                             std::to_string(p.min_level_time) + " s: no support level");
  out.support_levels = static_cast<int>(tops.size());
  const double yaw = travel_yaw(t, s, first, count, p.visit_gap, out.crossings);
  const std::vector<FootPoint> feet = foot_points(db, t, world, s, level, yaw);
  double lo_u = 1e30, hi_u = -1e30, lo_v = 1e30, hi_v = -1e30;
  for (const FootPoint& f : feet)
    lo_u = std::min(lo_u, f.u), hi_u = std::max(hi_u, f.u), lo_v = std::min(lo_v, f.v), hi_v = std::max(hi_v, f.v);
  const double m = p.foot_margin;
  const Clearance grid = motion_clearance(db, world, first, count, yaw, floor, lo_u - m, lo_v - m, hi_u + m, hi_v + m);
  CarveParams cp;
  cp.keep_out = std::min(cp.keep_out, p.keep_out);
  std::vector<Patch::Solid> boxes;
  for (const SolidTarget& target : level_targets(feet, tops, grid, p))
    for (const Patch::Solid& b : carve_level(grid, target, cp, out.lowered)) boxes.push_back(b);
  require(!boxes.empty(), "suggest box: the motion passes through every place the still feet suggest a top (no "
                          "solid is left outside the body's path); give the box by hand");
  std::stable_sort(boxes.begin(), boxes.end(), [](const Patch::Solid& a, const Patch::Solid& b) { return a.max_z < b.max_z; });
  out.standing = standing_frames(s, boxes, yaw);
  out.support_frames = static_cast<int>(s.size());
  out.worst_depth = deepest_joint(db, world, first, count, yaw, floor, boxes);
  out.box = frame_solids(boxes, yaw, floor);
  for (const Patch::Solid& b : boxes) out.levels.push_back(b.max_z);
  out.solids = boxes;
  out.notes = describe(out, yaw * 180.0 / 3.14159265358979323846, p.keep_out);
  return out;
}

}  // namespace mp::props
