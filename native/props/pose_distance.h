#pragma once
// The pose test of connect_prop's bridges (connect.h ConnectParams::
// pose_metric): the distance between two LibraryMotion frames, either
// similarity.h's weighted joint-rotation distance without the velocity terms
// (local rotations below the pelvis; the pelvis' orientation in its ground
// frame with any remaining heading twist removed) or the weighted RMS
// distance of the joint positions in the pelvis ground frame (from the
// caller's joint-position table, frame_positions.h).
#include <vector>

#include "library/patch.h"
#include "motion/quat.h"
#include "props/connect.h"
#include "props/frame_positions.h"

namespace mp::props {

class PoseDistance {
 public:
  // `table`: the joint positions of `m`'s frames (kept by the caller).
  // Throws mp::Error for weights of the wrong count, negative or all zero.
  PoseDistance(const LibraryMotion& m, const FramePositions& table, const std::vector<double>& weights,
               ConnectParams::PoseMetric metric);

  // The frame the next to_target distances are measured to.
  void prepare(int target);
  // Distance of frame a to the prepared frame.
  double to_target(int a) const { return distance(a, -1); }
  // The same, bit for bit, when it is below `limit`; otherwise a value >=
  // `limit` (the limit itself when the sum over joints stopped once its
  // part so far passed the limit: no term is negative). For callers that only keep frames below a
  // threshold: most frames far from the target stop after a few joints.
  double to_target_below(int a, double limit) const { return distance(a, limit); }

 private:
  double distance(int a, double limit) const;  // limit < 0: none
  Quat local(int f, int j) const;
  Quat rotation(int f, int j) const;
  const LibraryMotion* m_;
  const FramePositions* table_;
  bool positions_ = false;
  double weight_sum_ = 0;
  std::vector<Vec3> pt_;
  std::vector<Quat> rt_;
  int target_ = -1;
  int pelvis_ = 0;
  std::vector<int> chain_;
  std::vector<int> joints_;
  std::vector<double> weights_;
};

}  // namespace mp::props
