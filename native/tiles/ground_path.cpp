#include "tiles/ground_path.h"

#include <cmath>

#include "common/error.h"

namespace mp {

namespace {

// Joints from the root down to `joint`, root first.
std::vector<int> chain_to(const Skeleton& s, int joint) {
  std::vector<int> chain;
  for (int j = joint; j >= 0; j = s.joints[j].parent) chain.insert(chain.begin(), j);
  return chain;
}

}  // namespace

void pelvis_world_poses(const Database& db, std::vector<double>& positions, std::vector<double>& rotations) {
  const int frames = db.frame_count();
  const std::vector<int> chain = chain_to(db.skeleton, db.skeleton.pelvis());
  const Quat base = y_up_to_z_up();
  positions.assign(static_cast<size_t>(frames) * 3, 0.0);
  rotations.assign(static_cast<size_t>(frames) * 4, 0.0);
  for (int f = 0; f < frames; ++f) {
    Quat r = base;
    Vec3 p = Vec3::Zero();
    for (int j : chain) {
      p += r * load_vec3(db.translation(f, j));
      r = r * load_quat(db.rotation(f, j));
    }
    store_vec3(p, &positions[static_cast<size_t>(f) * 3]);
    store_quat(r.normalized(), &rotations[static_cast<size_t>(f) * 4]);
  }
}

GroundPath ground_path(const Database& db) {
  require(db.frame_count() > 0, "ground path: the database has no frames");
  std::vector<double> pos, rot;
  pelvis_world_poses(db, pos, rot);
  const int frames = db.frame_count();
  GroundPath g;
  g.x.resize(frames);
  g.y.resize(frames);
  g.yaw.resize(frames);
  g.height.resize(frames);

  // Forward axis from the data: mean of the travel direction in pelvis-local
  // coordinates, with the mean local up direction removed.
  Vec3 fwd_sum = Vec3::Zero(), up_sum = Vec3::Zero();
  const double min_speed = 0.3;  // [m/s] frames slower than this say nothing about forward
  for (const Take& t : db.takes) {
    for (int f = t.first_frame; f + 1 < t.first_frame + t.frame_count; ++f) {
      const Quat q = load_quat(&rot[static_cast<size_t>(f) * 4]);
      up_sum += q.conjugate() * Vec3::UnitZ();
      Vec3 v = load_vec3(&pos[static_cast<size_t>(f + 1) * 3]) - load_vec3(&pos[static_cast<size_t>(f) * 3]);
      v.z() = 0.0;
      if (v.norm() * db.fps < min_speed) continue;
      fwd_sum += q.conjugate() * v.normalized();
    }
  }
  Vec3 up = up_sum.norm() > 0 ? up_sum.normalized() : Vec3::UnitZ();
  Vec3 fwd = fwd_sum - fwd_sum.dot(up) * up;
  if (fwd.norm() < 1e-6) {
    // No motion to learn from (a standing take): any axis perpendicular to up.
    fwd = up.unitOrthogonal();
  }
  g.forward_axis = fwd.normalized();

  for (const Take& t : db.takes) {
    double prev = 0.0;
    for (int f = t.first_frame; f < t.first_frame + t.frame_count; ++f) {
      const Quat q = load_quat(&rot[static_cast<size_t>(f) * 4]);
      const Vec3 w = q * g.forward_axis;
      double yaw = std::atan2(w.y(), w.x());
      if (f > t.first_frame) yaw = prev + wrap_angle(yaw - prev);  // unwrap along the take
      prev = yaw;
      g.x[f] = pos[static_cast<size_t>(f) * 3 + 0];
      g.y[f] = pos[static_cast<size_t>(f) * 3 + 1];
      g.height[f] = pos[static_cast<size_t>(f) * 3 + 2];
      g.yaw[f] = yaw;
    }
  }
  return g;
}

}  // namespace mp
