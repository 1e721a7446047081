#include "props/prop_path.h"

#include <cmath>

#include "common/error.h"
#include "props/body_tracks.h"

namespace mp::props {

GroundPath prop_ground_path(const Database& db) {
  require(db.frame_count() > 0, "prop ground path: the database has no frames");
  const int joint = locomotion_joint(db.skeleton);
  std::vector<int> chain;
  for (int j = joint; j >= 0; j = db.skeleton.joints[j].parent) chain.insert(chain.begin(), j);
  const int frames = db.frame_count();
  std::vector<Vec3> pos(frames);
  std::vector<Quat> rot(frames);
  const Quat base = y_up_to_z_up();
  for (int f = 0; f < frames; ++f) {
    Quat r = base;
    Vec3 p = Vec3::Zero();
    for (int j : chain) {
      p += r * load_vec3(db.translation(f, j));
      r = r * load_quat(db.rotation(f, j));
    }
    pos[f] = p;
    rot[f] = r.normalized();
  }
  // Forward axis as in build/ground_path.cpp (mean local travel direction,
  // mean local up removed; frames slower than 0.3 m/s ignored).
  Vec3 fwd_sum = Vec3::Zero(), up_sum = Vec3::Zero();
  const double min_speed = 0.3;  // [m/s]
  for (const Take& t : db.takes)
    for (int f = t.first_frame; f + 1 < t.first_frame + t.frame_count; ++f) {
      up_sum += rot[f].conjugate() * Vec3::UnitZ();
      Vec3 v = pos[f + 1] - pos[f];
      v.z() = 0.0;
      if (v.norm() * db.fps < min_speed) continue;
      fwd_sum += rot[f].conjugate() * v.normalized();
    }
  const Vec3 up = up_sum.norm() > 0 ? up_sum.normalized() : Vec3::UnitZ();
  Vec3 fwd = fwd_sum - fwd_sum.dot(up) * up;
  if (fwd.norm() < 1e-6) fwd = up.unitOrthogonal();
  GroundPath g;
  g.forward_axis = fwd.normalized();
  g.x.resize(frames);
  g.y.resize(frames);
  g.yaw.resize(frames);
  g.height.resize(frames);
  for (const Take& t : db.takes) {
    double prev = 0.0;
    for (int f = t.first_frame; f < t.first_frame + t.frame_count; ++f) {
      const Vec3 w = rot[f] * g.forward_axis;
      double yaw = std::atan2(w.y(), w.x());
      if (f > t.first_frame) yaw = prev + mp::wrap_angle(yaw - prev);
      prev = yaw;
      g.x[f] = pos[f].x();
      g.y[f] = pos[f].y();
      g.height[f] = pos[f].z();
      g.yaw[f] = yaw;
    }
  }
  return g;
}

}  // namespace mp::props
