#include "props/solid_carving.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/error.h"
#include "props/body_tracks.h"
#include "props/support_levels.h"

namespace mp::props {

namespace {

constexpr double kMaxCells = 4e6;
constexpr int kMaxSteps = 64;  // sub-steps between two frames (a joint moving 1.3 m per frame)

struct Rect {
  int iu0 = 0, iv0 = 0, iu1 = -1, iv1 = -1;  // inclusive cells
  long area() const { return static_cast<long>(iu1 - iu0 + 1) * (iv1 - iv0 + 1); }
};

// The largest rectangle of set cells of `mask` (nu x nv, u fastest) whose
// sides are at least `min_side` cells: every maximal rectangle is found
// as the widest run over a row's column heights (the histogram method), so
// the largest one that is wide and tall enough is among them.
Rect largest_rect(const std::vector<char>& mask, int nu, int nv, int min_side) {
  std::vector<int> height(static_cast<size_t>(nu), 0), stack;
  Rect best;
  for (int iv = 0; iv < nv; ++iv) {
    for (int iu = 0; iu < nu; ++iu) height[iu] = mask[static_cast<size_t>(iv) * nu + iu] ? height[iu] + 1 : 0;
    stack.clear();
    for (int iu = 0; iu <= nu; ++iu) {
      const int h = iu < nu ? height[iu] : 0;
      while (!stack.empty() && height[stack.back()] >= h) {
        const int top = height[stack.back()];
        stack.pop_back();
        const int left = stack.empty() ? 0 : stack.back() + 1, width = iu - left;
        const Rect r{left, iv - top + 1, iu - 1, iv};
        if (top >= min_side && width >= min_side && r.area() > best.area()) best = r;
      }
      stack.push_back(iu);
    }
  }
  return best;
}

// Lowers `low` at the cell under (u, v) to z.
void mark(Clearance& c, double u, double v, double z) {
  const double fu = (u - c.u0) / c.cell, fv = (v - c.v0) / c.cell;
  if (fu < 0 || fv < 0 || fu >= c.nu || fv >= c.nv) return;
  float& slot = c.low[static_cast<size_t>(fv) * c.nu + static_cast<size_t>(fu)];
  slot = std::min(slot, static_cast<float>(z));
}

}  // namespace

int Clearance::iu_of(double u) const {
  return std::clamp(static_cast<int>(std::floor((u - u0) / cell)), 0, nu - 1);
}

int Clearance::iv_of(double v) const {
  return std::clamp(static_cast<int>(std::floor((v - v0) / cell)), 0, nv - 1);
}

Clearance motion_clearance(const Database& db, const std::vector<double>& world, int first, int count, double yaw,
                           double floor, double min_u, double min_v, double max_u, double max_v, double cell) {
  require(std::isfinite(min_u + min_v + max_u + max_v) && max_u >= min_u && max_v >= min_v && cell > 0,
          "prop solids: the region to carve is not finite");
  Clearance c;
  c.yaw = yaw;
  c.cell = std::max(cell, std::sqrt((max_u - min_u + 2 * cell) * (max_v - min_v + 2 * cell) / kMaxCells));
  c.u0 = min_u - c.cell;
  c.v0 = min_v - c.cell;
  c.nu = static_cast<int>(std::ceil((max_u - c.u0) / c.cell)) + 1;
  c.nv = static_cast<int>(std::ceil((max_v - c.v0) / c.cell)) + 1;
  c.low.assign(static_cast<size_t>(c.nu) * c.nv, std::numeric_limits<float>::infinity());
  const int J = db.joint_count();
  const std::vector<char> body = body_joints(db.skeleton);
  const double cs = std::cos(yaw), sn = std::sin(yaw);
  auto uvz = [&](int f, int j, double out[3]) {
    const double* w = &world[(static_cast<size_t>(f) * J + j) * 3];
    out[0] = cs * w[0] + sn * w[1];
    out[1] = -sn * w[0] + cs * w[1];
    out[2] = w[2] - floor;
  };
  for (int f = first; f < first + count; ++f)
    for (int j = 0; j < J; ++j) {
      if (!body[j]) continue;
      double b[3], a[3];
      uvz(f, j, b);
      mark(c, b[0], b[1], b[2]);
      if (f == first) continue;
      uvz(f - 1, j, a);
      const int steps = std::min(kMaxSteps, static_cast<int>(std::max(std::abs(b[0] - a[0]), std::abs(b[1] - a[1])) / c.cell));
      for (int k = 1; k < steps; ++k) {
        const double t = static_cast<double>(k) / steps;
        mark(c, a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2]));
      }
    }
  return c;
}

std::vector<Patch::Solid> carve_target(const Clearance& c, const SolidTarget& t, const CarveParams& p) {
  const int iu0 = c.iu_of(t.min_u), iu1 = c.iu_of(t.max_u), iv0 = c.iv_of(t.min_v), iv1 = c.iv_of(t.max_v);
  const int nu = iu1 - iu0 + 1, nv = iv1 - iv0 + 1;
  // Free cells at a few heights from the top down to the lowest top: a
  // joint passed over them no lower than that height.
  constexpr int kHeights = 4;
  std::vector<char> free[kHeights];
  double height[kHeights];
  for (int k = 0; k < kHeights; ++k) {
    height[k] = t.top - (t.top - t.lowest_top) * k / (kHeights - 1);
    free[k].assign(static_cast<size_t>(nu) * nv, 0);
    for (int iv = 0; iv < nv; ++iv)
      for (int iu = 0; iu < nu; ++iu)
        free[k][static_cast<size_t>(iv) * nu + iu] = c.low_at(iu0 + iu, iv0 + iv) + p.keep_out >= height[k];
  }
  const int min_side = std::max(1, static_cast<int>(std::ceil(p.min_side / c.cell - 1e-9)));
  const double cell_area = c.cell * c.cell;
  std::vector<Patch::Solid> out;
  double first_area = 0;
  while (static_cast<int>(out.size()) < p.max_boxes) {
    // The largest box at each height; the highest one nearly as large as
    // the largest (a toe at an edge does not lower a whole top).
    Rect rect[kHeights];
    long most = 0;
    for (int k = 0; k < kHeights; ++k) most = std::max(most, (rect[k] = largest_rect(free[k], nu, nv, min_side)).area());
    const double area = static_cast<double>(most) * cell_area;
    if (most <= 0 || area < p.min_area || area < p.min_fraction * first_area) break;
    int k = 0;
    while (static_cast<double>(rect[k].area()) < p.prefer_higher * static_cast<double>(most)) ++k;
    const Rect r = rect[k];
    if (out.empty()) first_area = static_cast<double>(r.area()) * cell_area;
    double top = t.top;
    for (int iv = r.iv0; iv <= r.iv1; ++iv)
      for (int iu = r.iu0; iu <= r.iu1; ++iu) {
        top = std::min(top, c.low_at(iu0 + iu, iv0 + iv) + p.keep_out);
        for (std::vector<char>& m : free) m[static_cast<size_t>(iv) * nu + iu] = 0;
      }
    out.push_back({static_cast<float>(c.u_of(iu0 + r.iu0)), static_cast<float>(c.v_of(iv0 + r.iv0)), 0.0f,
                   static_cast<float>(c.u_of(iu0 + r.iu1 + 1)), static_cast<float>(c.v_of(iv0 + r.iv1 + 1)),
                   static_cast<float>(top)});
  }
  return out;
}

double deepest_joint(const Database& db, const std::vector<double>& world, int first, int count, double yaw,
                     double floor, const std::vector<Patch::Solid>& solids) {
  const int J = db.joint_count();
  const std::vector<char> body = body_joints(db.skeleton);
  const double cs = std::cos(yaw), sn = std::sin(yaw);
  double worst = 0;
  for (int f = first; f < first + count; ++f)
    for (int j = 0; j < J; ++j) {
      if (!body[j]) continue;
      const double* w = &world[(static_cast<size_t>(f) * J + j) * 3];
      const double u = cs * w[0] + sn * w[1], v = -sn * w[0] + cs * w[1];
      for (const Patch::Solid& b : solids) worst = std::max(worst, depth_in(b, u, v, w[2] - floor));
    }
  return worst;
}

PropBox frame_solids(std::vector<Patch::Solid>& solids, double yaw, double floor) {
  require(!solids.empty(), "prop solids: no solid left to frame");
  Patch::Solid all = solids.front();
  for (const Patch::Solid& b : solids) {
    all.min_x = std::min(all.min_x, b.min_x), all.min_y = std::min(all.min_y, b.min_y);
    all.max_x = std::max(all.max_x, b.max_x), all.max_y = std::max(all.max_y, b.max_y);
    all.max_z = std::max(all.max_z, b.max_z);
  }
  for (Patch::Solid& b : solids) {
    b.min_x -= all.min_x, b.max_x -= all.min_x, b.min_y -= all.min_y, b.max_y -= all.min_y;
    b.min_z = 0.0f;
  }
  const double mu = 0.5 * (all.min_x + all.max_x), mv = 0.5 * (all.min_y + all.max_y);
  const double c = std::cos(yaw), s = std::sin(yaw);
  return {c * mu - s * mv, s * mu + c * mv, floor + 0.5 * all.max_z, all.max_x - all.min_x, all.max_y - all.min_y,
          all.max_z, yaw};
}

}  // namespace mp::props
