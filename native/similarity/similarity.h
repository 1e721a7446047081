#pragma once
// Frame similarity over a whole motion database (after Lee et al. 2002):
// for every frame, the frames whose pose and joint velocities are close to
// it, as one compressed-sparse-row table (memory proportional to the result).
//
// The distance between frames a and b (docs/similarity.md; its one
// definition, shared with the runtime, is motion/frame_distance.h) is
//
//   D(a, b)^2 = sum_k w_k * theta_k(a, b)^2
//             + nu^2 * sum_k w_k * |omega_k(a) - omega_k(b)|^2
//             + mu^2 * |v(a) - v(b)|^2
//
//   theta_k   geodesic angle [rad] between the two rotations of joint k:
//             local (parent-relative) for joints below the pelvis; for the
//             pelvis its world orientation with the heading (twist about
//             the world up axis) removed, so heading does not count.
//   omega_k   angular velocity [rad/s] of that same rotation, in the joint's
//             own frame, from the previous and next frame of the same take
//             (one-sided at take ends; zero for one-frame takes). For the
//             pelvis the full world orientation is differentiated (the body
//             rate is heading-invariant and includes the turning rate).
//   v         pelvis linear velocity [m/s] in its heading frame (horizontal
//             speed, sideways speed, vertical speed): heading-invariant.
//   w_k       joint weights, nu [s] velocity weight, mu [s/m * rad] root
//             velocity weight (SimilarityParams).
// Root horizontal position and heading never enter. Joints above the pelvis
// (Bandai's static joint_Root) have weight 0 and are never read.
// With the default weights (summing to 1) D is a weighted RMS angle in
// radians ("weighted radians"); the threshold is in the same unit.
#include <cstdint>
#include <string>
#include <vector>

#include "common/progress.h"
#include "motion/database.h"
#include "motion/frame_distance.h"  // the distance's one definition, default_joint_weights

namespace mp {

struct SimilarityParams {
  // Per-joint weights w_k, one per skeleton joint, used as given [1]. Empty
  // = the default (default_joint_weights): joints at and below the pelvis
  // get 1 / (1 + depth below the pelvis), joints without children (end effectors: head, hands, toes)
  // and joints named in `ignored_joints` (with their subtrees) get 0, and
  // the weights are scaled to sum to 1. Joints above the pelvis always get 0.
  // [Limit: >= 0, finite, at least one > 0]
  std::vector<double> joint_weights;
  // Names of joints (and their subtrees) left out of the default weights,
  // e.g. fingers of a hand that has them. Ignored when joint_weights is set.
  std::vector<std::string> ignored_joints;
  // nu: seconds of joint angular velocity that weigh like one radian of
  // angle [s]. 0 disables the velocity term. [Limit: >= 0]
  double velocity_weight = kDefaultVelocityWeight;
  // mu: weight of the pelvis linear velocity difference [rad per m/s].
  // 0 disables it. [Limit: >= 0]
  double root_velocity_weight = kDefaultRootVelocityWeight;
  // Frames closer than this are similar [weighted rad]. [Limit: > 0]
  double threshold = 0.08;
  // Keep at most this many nearest neighbours per frame (ties broken by the
  // lower frame index); 0 = all below the threshold. [Limit: >= 0]
  int top_k = 0;
  // Frames within +-exclude_window of a frame in the same take are not its
  // neighbours (the frame itself never is). [frames, Limit: >= 0]
  int exclude_window = 0;
  // Worker threads; 0 = std::thread::hardware_concurrency(). [Limit: >= 0]
  int threads = 0;
  // Compare every pair exactly instead of pruning with lower bounds (same
  // result, much slower; the reference for tests and benchmarks).
  bool brute_force = false;
};

// What the search did (for benchmarks and build reports).
struct SimilarityStats {
  std::int64_t window_pairs = 0;        // pairs in tree leaves within reach (box bounds passed)
  std::int64_t projected_survivors = 0; // pairs passing the projected lower bound
  std::int64_t embedded_survivors = 0;  // pairs passing the full embedding bound (exact distance taken)
  int joints_using_abs = 0;             // joints with the weaker sign-free bound
  double seconds_features = 0, seconds_bounds = 0, seconds_pairs = 0, seconds_lists = 0;
};

// Neighbour lists in CSR form. The neighbours of frame f are
// neighbours[offsets[f] .. offsets[f+1]), sorted by frame index, with their
// distances D(f, n) [weighted rad] at the same positions. Without top_k the
// relation is symmetric (n in f's list <=> f in n's list) over the listed
// rows: an index of some rows only (compute_similarity_rows) has the other
// rows empty, whatever their neighbours.
struct SimilarityIndex {
  std::vector<std::int64_t> offsets;     // frame_count + 1 entries, offsets[0] = 0
  std::vector<std::int32_t> neighbours;  // database frame indices
  std::vector<float> distances;          // same length as neighbours
  SimilarityParams params;               // the parameters used (weights filled in)
  SimilarityStats stats;
  // Per frame 1 when its row holds its list; empty = every row does.
  std::vector<std::uint8_t> listed;

  int frame_count() const { return offsets.empty() ? 0 : static_cast<int>(offsets.size()) - 1; }
  std::int64_t pair_count() const { return offsets.empty() ? 0 : offsets.back(); }
  bool row_listed(int f) const { return listed.empty() || listed[static_cast<size_t>(f)] != 0; }
  int listed_count() const;
  int neighbour_count(int f) const { return static_cast<int>(offsets[f + 1] - offsets[f]); }
  const std::int32_t* neighbours_of(int f) const { return neighbours.data() + offsets[f]; }
  const float* distances_of(int f) const { return distances.data() + offsets[f]; }
  // Distance to `other` if it is in f's list, else a negative value.
  double distance_if_neighbour(int f, int other) const;
};

// All similar pairs of the database, exactly (the same sets as comparing
// every pair with frame_distance). Throws mp::Error on bad parameters,
// mp::Cancelled when progress asks to stop.
SimilarityIndex compute_similarity(const Database& db, const SimilarityParams& params,
                                   Progress* progress = nullptr);

// The lists of the frames in `rows` only (any order, repeats allowed), each
// exactly as compute_similarity gives it; every other row is empty
// (SimilarityIndex::listed). The pair search then compares only pairs with a
// listed end: for a tenth of the rows about a fifth of the work. Throws
// mp::Error on a frame out of range, as compute_similarity otherwise.
SimilarityIndex compute_similarity_rows(const Database& db, const SimilarityParams& params,
                                        const std::vector<int>& rows, Progress* progress = nullptr);

// D(a, b) for two database frames [weighted rad].
double frame_distance(const Database& db, int a, int b, const SimilarityParams& params);

}  // namespace mp
