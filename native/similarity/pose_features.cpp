#include "similarity/pose_features.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"
#include "common/parallel.h"
#include "motion/frame_distance.h"

namespace mp {

namespace {

// Rotation vector (axis * angle, angle in [0, pi]) of a unit quaternion.
Vec3 rotation_vector(Quat q) {
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const Vec3 v = q.vec();
  const double s = v.norm();
  if (s < 1e-300) return Vec3::Zero();
  return v * (2.0 * std::atan2(s, q.w()) / s);
}

// q with its twist about world Z removed: what is left after turning the
// heading to 0, invariant under any world rotation about Z.
Quat without_heading(const Quat& q, Quat* heading) {
  Quat t(q.w(), 0.0, 0.0, q.z());
  const double n = t.norm();
  t = n > 1e-12 ? Quat(t.w() / n, 0.0, 0.0, t.z() / n) : Quat::Identity();
  if (heading) *heading = t;
  return (t.conjugate() * q).normalized();
}

struct PelvisPose {
  Quat rotation;  // world, Blender axes
  Vec3 position;  // world, Blender axes
};

PelvisPose pelvis_pose(const Database& db, int frame, const std::vector<int>& chain) {
  Quat r = y_up_to_z_up();
  Vec3 p = Vec3::Zero();
  for (int j : chain) {
    p = p + r * load_vec3(db.translation(frame, j));
    r = r * load_quat(db.rotation(frame, j));
  }
  return {r.normalized(), p};
}

}  // namespace

SimilarityParams resolved_params(const Database& db, const SimilarityParams& params) {
  SimilarityParams p = params;
  const int n = db.joint_count();
  require(n > 0, "similarity: the database has no skeleton");
  require(std::isfinite(p.threshold) && p.threshold > 0, "similarity: threshold must be > 0");
  require(std::isfinite(p.velocity_weight) && p.velocity_weight >= 0, "similarity: velocity_weight must be >= 0");
  require(std::isfinite(p.root_velocity_weight) && p.root_velocity_weight >= 0,
          "similarity: root_velocity_weight must be >= 0");
  require(p.top_k >= 0, "similarity: top_k must be >= 0");
  require(p.exclude_window >= 0, "similarity: exclude_window must be >= 0");
  require(p.threads >= 0, "similarity: threads must be >= 0");
  if (p.joint_weights.empty()) {
    p.joint_weights = default_joint_weights(db.skeleton, p.ignored_joints);
  } else {
    require(static_cast<int>(p.joint_weights.size()) == n,
            "similarity: joint_weights has " + std::to_string(p.joint_weights.size()) +
                " values, the skeleton has " + std::to_string(n) + " joints");
    const int pelvis = db.skeleton.pelvis();
    for (int j = 0; j < n; ++j) {
      require(std::isfinite(p.joint_weights[j]) && p.joint_weights[j] >= 0,
              "similarity: joint weight of '" + db.skeleton.joints[j].name + "' must be finite and >= 0");
    }
    // Joints above the pelvis carry the heading (Bandai joint_Root): never counted.
    for (int j = db.skeleton.joints[pelvis].parent; j >= 0; j = db.skeleton.joints[j].parent) p.joint_weights[j] = 0;
  }
  bool any = false;
  for (double w : p.joint_weights) any = any || w > 0;
  require(any, "similarity: every joint weight is 0");
  return p;
}

PoseFeatures compute_pose_features(const Database& db, const SimilarityParams& resolved,
                                   const std::vector<int>* frames, int threads) {
  PoseFeatures out;
  const int pelvis = db.skeleton.pelvis();
  for (int j = 0; j < db.joint_count(); ++j) {
    if (resolved.joint_weights[j] > 0) {
      out.joints.push_back(j);
      out.weights.push_back(resolved.joint_weights[j]);
    }
  }
  out.velocity_weight = resolved.velocity_weight;
  out.root_velocity_weight = resolved.root_velocity_weight;
  std::vector<int> chain;  // root .. pelvis
  for (int j = pelvis; j >= 0; j = db.skeleton.joints[j].parent) chain.push_back(j);
  std::reverse(chain.begin(), chain.end());

  const int total = db.frame_count();
  out.frames = frames ? static_cast<int>(frames->size()) : total;
  const int K = out.joint_count();
  out.rotations.resize(static_cast<size_t>(out.frames) * K * 4);
  out.angular_velocities.resize(static_cast<size_t>(out.frames) * K * 3);
  out.root_velocities.resize(static_cast<size_t>(out.frames) * 3);

  auto rotation_of = [&](int frame, int j, const PelvisPose* pose) -> Quat {
    if (j == pelvis) return pose->rotation;
    return load_quat(db.rotation(frame, j)).normalized();
  };
  auto work = [&](int begin, int end) {
    for (int i = begin; i < end; ++i) {
      const int f = frames ? (*frames)[i] : i;
      require(f >= 0 && f < total, "similarity: frame " + std::to_string(f) + " out of range");
      const Take& take = db.takes[db.take_of(f)];
      const int prev = std::max(take.first_frame, f - 1);
      const int next = std::min(take.first_frame + take.frame_count - 1, f + 1);
      const double dt = (next - prev) * db.frame_time();
      const PelvisPose here = pelvis_pose(db, f, chain);
      const PelvisPose before = pelvis_pose(db, prev, chain);
      const PelvisPose after = pelvis_pose(db, next, chain);
      Quat heading;
      const Quat level = without_heading(here.rotation, &heading);
      double* rot = out.rotations.data() + static_cast<size_t>(i) * K * 4;
      double* vel = out.angular_velocities.data() + static_cast<size_t>(i) * K * 3;
      for (int k = 0; k < K; ++k) {
        const int j = out.joints[k];
        store_quat(j == pelvis ? level : rotation_of(f, j, &here), rot + 4 * k);
        Vec3 w = Vec3::Zero();
        if (dt > 0) w = rotation_vector(rotation_of(prev, j, &before).conjugate() * rotation_of(next, j, &after)) / dt;
        store_vec3(w, vel + 3 * k);
      }
      Vec3 v = Vec3::Zero();
      if (dt > 0) v = heading.conjugate() * ((after.position - before.position) / dt);
      store_vec3(v, out.root_velocities.data() + static_cast<size_t>(i) * 3);
    }
  };
  threads = std::max(1, std::min(threads, out.frames / 512 + 1));
  if (threads == 1) {
    work(0, out.frames);
  } else {
    const int chunk = (out.frames + threads - 1) / threads;
    parallel_tasks(threads, threads, [&](int t, int) { work(t * chunk, std::min(out.frames, (t + 1) * chunk)); });
  }
  return out;
}

double feature_distance2(const PoseFeatures& f, int a, int b, double limit2) {
  const FrameFeatures<double> fa{f.rotation(a), f.angular_velocity(a), f.root_velocity(a)};
  const FrameFeatures<double> fb{f.rotation(b), f.angular_velocity(b), f.root_velocity(b)};
  return frame_distance2(fa, fb, f.weights.data(), f.joint_count(), f.velocity_weight, f.root_velocity_weight, limit2);
}

}  // namespace mp
