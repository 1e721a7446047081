#pragma once
// Per-frame pose features for the similarity distance (similarity.h): the
// rotations and angular velocities of the weighted joints and the pelvis
// velocity in its heading frame, frame-major so one frame's features are
// contiguous (the exact distance reads two frames at a time).
#include <cstdint>
#include <vector>

#include "motion/database.h"
#include "similarity/similarity.h"

namespace mp {

struct PoseFeatures {
  int frames = 0;
  std::vector<int> joints;       // database joint of each feature joint (weight > 0)
  std::vector<double> weights;   // w_k of each feature joint
  // frames x joints x 4 (w, x, y, z): local rotation, or the pelvis world
  // orientation without heading, in Blender axes.
  std::vector<double> rotations;
  // frames x joints x 3: angular velocity [rad/s] in the joint's own frame.
  std::vector<double> angular_velocities;
  // frames x 3: pelvis linear velocity in its heading frame [m/s].
  std::vector<double> root_velocities;
  double velocity_weight = 0, root_velocity_weight = 0;

  int joint_count() const { return static_cast<int>(joints.size()); }
  const double* rotation(int f) const { return rotations.data() + static_cast<size_t>(f) * joints.size() * 4; }
  const double* angular_velocity(int f) const {
    return angular_velocities.data() + static_cast<size_t>(f) * joints.size() * 3;
  }
  const double* root_velocity(int f) const { return root_velocities.data() + static_cast<size_t>(f) * 3; }
};

// Weights checked and filled in (defaults when empty); throws mp::Error.
SimilarityParams resolved_params(const Database& db, const SimilarityParams& params);

// Features of `frames` database frames (all frames when `frames` is null):
// row i of the result belongs to database frame frames[i]. Multi-threaded.
PoseFeatures compute_pose_features(const Database& db, const SimilarityParams& resolved,
                                   const std::vector<int>* frames = nullptr, int threads = 1);

// D(a, b)^2 between rows a and b. Stops early (returning a value > limit2)
// once the partial sum exceeds `limit2`.
double feature_distance2(const PoseFeatures& f, int a, int b, double limit2);

}  // namespace mp
