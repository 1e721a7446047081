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

// Two LibraryMotion frames a patch plays one after the other (f1 = f0 + 1:
// consecutive capture frames) and the pelvis ground step between them in
// f0's heading frame [m per frame]; f0 = -1 when there are none.
struct FrameStep {
  int f0 = -1, f1 = -1;
  double gx = 0, gy = 0;
  bool valid() const { return f0 >= 0; }
};
// The step from sample a to sample b of p (invalid unless b's frame follows a's).
FrameStep sample_step(const Patch& p, int a, int b);
using PortalVelocity = FrameStep;
// How patch p moves at a portal: an entry's first two played frames (of the
// first connection from it), an exit's last two.
PortalVelocity portal_velocity(const Patch& p, int portal, bool entry);

class PoseDistance {
 public:
  // `table`: the joint positions of `m`'s frames (kept by the caller).
  // Throws mp::Error for weights of the wrong count, negative or all zero.
  PoseDistance(const LibraryMotion& m, const FramePositions& table, const std::vector<double>& weights,
               ConnectParams::PoseMetric metric);

  // The frame the next to_target distances are measured to.
  void prepare(int target);
  // Distance of frame a to the prepared frame.
  double to_target(int a) const;
  // The motion to compare with next: the velocity term of the match.
  void prepare_step(const FrameStep& target) { step_ = target; }
  // Weighted RMS difference of the joint velocities (positions in the
  // pelvis ground frame, the same weights as the pose) and the pelvis
  // ground velocity, between `a` and the prepared step [m per frame];
  // -1 when either is invalid.
  double step_to_target(const FrameStep& a) const;

 private:
  Quat local(int f, int j) const;
  Quat rotation(int f, int j) const;
  const LibraryMotion* m_;
  const FramePositions* table_;
  bool positions_ = false;
  double weight_sum_ = 0;
  std::vector<Vec3> pt_;
  std::vector<Quat> rt_;
  int target_ = -1;
  FrameStep step_;
  int pelvis_ = 0;
  std::vector<int> chain_;
  std::vector<int> joints_;
  std::vector<double> weights_;
};

}  // namespace mp::props
