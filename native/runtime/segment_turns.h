#pragma once
// Turning inside a segment (docs/runtime.md "Turns inside a segment"): the
// places where a character playing tile connection A may leave it for
// connection B of the same tile, mid-way, without waiting for A's exit.
//
// A turn (A, i) -> (B, j) joins sample i of A to sample j of B when, in the
// tile's frame, the two samples stand within `position_tolerance` of each
// other and head within `heading_tolerance`, and the played poses are
// within `threshold` of each other by the transition distance below. The
// crowd plays B from sample j on at the frame A would have played sample i,
// with the junction blending tile junctions get, so the only change a turn
// makes to the motion is one more blended junction.
//
// Transition distance (weighted radians, the unit of the tiles' similarity
// threshold): D^2 = sum_k w_k theta_k^2 + nu^2 sum_k w_k |omega_k(a) -
// omega_k(b)|^2 + mu^2 |v(a) - v(b)|^2 over the pelvis (its orientation in
// the ground heading frame) and the joints below it (local rotations), w_k =
// 1 / (1 + depth below the pelvis), 0 for joints without children, summing
// to 1; omega_k the joint's rotation rate towards the next played sample
// [rad/s], v the pelvis ground velocity in its heading frame [m/s]. The
// runtime sees no build code, so this is evaluated here on the played
// samples (the next sample of the same connection gives the velocities).
//
// Built once per floor patch a layout uses, from the library alone.
#include <cstdint>
#include <vector>

#include "library/patch.h"

namespace mp {

struct SegmentTurnParams {
  double position_tolerance = 0.05;  // [m, > 0] sample ground points this close
  double heading_tolerance = 0.1;    // [rad, > 0] headings this close
  double threshold = 0.15;           // [weighted rad, > 0] transition distance below this (the tiles' default similarity threshold)
  int stride = 4;                    // [frames, >= 1] turn points on A at every stride-th sample
  int min_tail = 8;                  // [frames, >= 1] B must still play this many samples after j (and A after i)
  int max_per_point = 4;             // [>= 1] at most this many turns per point of A (the nearest pose per exit, nearest first)
  double velocity_weight = 0.1;      // nu [s]
  double root_velocity_weight = 0.1; // mu [rad s / m]
};

struct SegmentTurn {
  std::int32_t at = 0;        // sample index in A where the character leaves it
  std::int32_t to_conn = -1;  // connection B of the same patch
  std::int32_t to_sample = 0; // sample index in B played at that frame
  float distance = 0;         // transition distance [weighted rad]
};

class SegmentTurns {
 public:
  // Tables for the floor patches listed (library patch indices); throws
  // mp::Error for parameters out of range. `lib` must outlive this.
  SegmentTurns(const Library& lib, const std::vector<int>& patches, const SegmentTurnParams& params);

  // Turns out of connection `conn` of `patch`, ascending by `at` (then
  // nearest first): [first, last). Empty for patches not tabled.
  const SegmentTurn* begin(int patch, int conn) const;
  const SegmentTurn* end(int patch, int conn) const;
  std::int64_t count() const { return count_; }
  const SegmentTurnParams& params() const { return params_; }

  // The transition distance from sample i of connection a to sample j of
  // connection b of `patch` (what the tables compare with the threshold).
  double distance(int patch, int a, int i, int b, int j) const;

 private:
  struct PatchTurns {
    std::vector<std::int32_t> begin;  // connections + 1 offsets into turns
    std::vector<SegmentTurn> turns;
  };
  void build_patch(int patch);
  double pose_distance2(std::int32_t fa, std::int32_t fa_next, std::int32_t fb, std::int32_t fb_next, double limit2) const;
  double root_velocity2(const RootSample* a, const RootSample* a_next, const RootSample* b, const RootSample* b_next) const;

  const Library* lib_;
  SegmentTurnParams params_;
  std::vector<int> joints_;       // weighted joints, the pelvis first
  std::vector<double> weights_;   // their weights
  std::vector<float> rot_;        // per library frame, per weighted joint: rotation (w, x, y, z)
  std::vector<PatchTurns> patches_;
  std::int64_t count_ = 0;
};

}  // namespace mp
