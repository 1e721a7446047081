#include "props/feet_check.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"
#include "props/body_tracks.h"
#include "props/support_levels.h"
#include "tiles/json_text.h"

namespace mp::props {

namespace {

double pct(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5))];
}

}  // namespace

std::string FootReport::json() const {
  JsonObject j;
  j.add("floor_contacts", floor_contacts)
      .add("top_contacts", top_contacts)
      .add("still_in_air", air_still)
      .add("floor_error_cm_median", floor_median_cm)
      .add("floor_error_cm_p95", floor_p95_cm)
      .add("floor_error_cm_max", floor_max_cm)
      .add("top_error_cm_median", top_median_cm)
      .add("top_error_cm_p95", top_p95_cm)
      .add("top_error_cm_max", top_max_cm)
      .add("penetrating_joint_frames", penetrating)
      .add("max_penetration_cm", max_penetration_cm)
      .add("min_clearance_cm", min_clearance_cm)
      .add("joints_inside", joints_inside)
      .add("worst_joint_depth_cm", worst_joint_depth_cm)
      .add("worst_joint", worst_joint);
  return j.str();
}

namespace {

// The top nearest `h` among the solids whose footprint (grown by m) holds
// (x, y); returns false when no solid is under the point.
bool nearest_top(const std::vector<Patch::Solid>& solids, double x, double y, double h, double m, double& top) {
  bool any = false;
  for (const Patch::Solid& b : solids)
    if (x >= b.min_x - m && x <= b.max_x + m && y >= b.min_y - m && y <= b.max_y + m &&
        (!any || std::abs(h - b.max_z) < std::abs(h - top))) {
      top = b.max_z;
      any = true;
    }
  return any;
}

// Depth inside the union of the solids (deepest box), <= 0 outside; and
// the clearance above the highest top whose footprint holds the point.
double union_depth(const std::vector<Patch::Solid>& solids, double x, double y, double z, double& clearance) {
  double d = -1e9;
  clearance = 1e9;
  for (const Patch::Solid& b : solids) {
    d = std::max(d, depth_in(b, x, y, z));
    if (x >= b.min_x && x <= b.max_x && y >= b.min_y && y <= b.max_y) clearance = std::min(clearance, z - b.max_z);
  }
  return d;
}

}  // namespace

FootReport check_feet(const Database& db, const GroundPath& path, const std::vector<ConnSpec>& connections,
                      const std::vector<Patch::Solid>& solids, const std::vector<double>& take_floor,
                      const PropParams& params) {
  const int J = db.joint_count();
  std::vector<double> world(static_cast<size_t>(db.frame_count()) * J * 3);
  forward_kinematics_all(db, true, world.data(), nullptr);
  const BodyTracks t = body_tracks(db, {}, &world);
  require(take_floor.size() == db.takes.size(), "feet check: one floor per take expected");
  const std::vector<char> body = body_joints(db.skeleton);
  std::vector<char> is_foot(J, 0);
  for (int s = 0; s < 2; ++s)
    for (int j : t.foot_joints[s]) is_foot[j] = 1;
  const double m = params.footprint_margin, deep = 0.02;
  FootReport r;
  std::vector<double> floor_err, top_err;
  double min_clear = 1e9, worst = 0;
  for (const ConnSpec& c : connections) {
    std::vector<RootSample> samples;
    append_samples(c, path, samples);
    size_t i = 0;
    for (const PlacedRun& run : c.runs) {
      const double cs = std::cos(run.theta), sn = std::sin(run.theta);
      for (int f = run.first; f < run.first + run.count; ++f, ++i) {
        // Edit offset of this frame = edited pelvis - rigidly placed pelvis.
        const double px = cs * path.x[f] - sn * path.y[f] + run.tx, py = sn * path.x[f] + cs * path.y[f] + run.ty;
        const double ox = samples[i].x - px, oy = samples[i].y - py;
        const double z0 = take_floor[static_cast<size_t>(t.take_of[f])];
        auto placed = [&](const double* w, double& X, double& Y) {
          X = cs * w[0] - sn * w[1] + run.tx + ox;
          Y = sn * w[0] + cs * w[1] + run.ty + oy;
        };
        for (int s = 0; s < 2; ++s) {
          if (!t.is_still(f, s)) continue;
          double X, Y, top = 0;
          placed(t.foot_at(f, s), X, Y);
          const double h = t.foot_at(f, s)[2] - z0;
          if (nearest_top(solids, X, Y, h, m, top) && top > 0.5 * params.contact_band &&
              std::abs(h - top) < params.contact_band) {
            ++r.top_contacts;
            top_err.push_back(std::abs(h - top) * 100);
          } else if (h < params.contact_band) {
            ++r.floor_contacts;
            floor_err.push_back(std::abs(h) * 100);
          } else {
            ++r.air_still;
          }
        }
        for (int j = 0; j < J; ++j) {
          if (!body[j]) continue;
          const double* w = &world[(static_cast<size_t>(f) * J + j) * 3];
          double X, Y, clear;
          placed(w, X, Y);
          const double d = union_depth(solids, X, Y, w[2] - z0, clear);
          if (d > worst) {
            worst = d;
            r.worst_joint = db.skeleton.joints[j].name;
          }
          if (d > deep) ++r.joints_inside;
          if (!is_foot[j]) continue;
          min_clear = std::min(min_clear, clear);
          if (d <= deep) continue;
          ++r.penetrating;
          r.max_penetration_cm = std::max(r.max_penetration_cm, d * 100);
        }
      }
    }
  }
  r.worst_joint_depth_cm = worst * 100;
  r.floor_median_cm = pct(floor_err, 0.5);
  r.floor_p95_cm = pct(floor_err, 0.95);
  r.floor_max_cm = pct(floor_err, 1.0);
  r.top_median_cm = pct(top_err, 0.5);
  r.top_p95_cm = pct(top_err, 0.95);
  r.top_max_cm = pct(top_err, 1.0);
  r.min_clearance_cm = min_clear < 1e8 ? min_clear * 100 : 0.0;
  return r;
}

}  // namespace mp::props
