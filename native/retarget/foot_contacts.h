#pragma once
// Floor and foot-contact detection on world joint positions (the two-bone
// leg IK that keeps planted feet in place is motion/two_bone_ik.h).
// Positions are frames x joints x 3 in the file's axes (BVH: Y up), over one
// take; `up` is the vertical axis index (1 for BVH).
#include <cstdint>
#include <vector>

#include "motion/quat.h"
#include "motion/two_bone_ik.h"  // two_bone_ik: the leg IK, shared with the runtime

namespace mp {

struct ContactOptions {
  // A foot is in contact while its ankle is at most this far above its
  // standing height (the take's 10th-percentile ankle height above the floor)
  // [leg lengths, > 0; default 0.06 = about 5 cm on a 0.85 m leg].
  double height_tolerance = 0.06;
  // ... and moves horizontally slower than this [leg lengths per second, > 0;
  // default 0.5 = about 0.4 m/s; walking swing speeds are 3-5 m/s].
  double speed_threshold = 0.5;
  // Contacts shorter than this are dropped [seconds, >= 0].
  double min_duration = 0.05;
  // Foot IK fades in and out over this time around each contact [seconds, >= 0].
  double blend_time = 0.1;
};

// Floor height of one take: the median lowest foot point (over `foot_points`,
// e.g. ankles and toes) over frames where that point is slow and
// near the take's lowest 10 %; falls back to the 5th percentile of the
// lowest point.
double detect_floor(const double* positions, int frames, int joints, const std::vector<int>& foot_points,
                    double fps, double leg_length, int up = 1);

// Per-frame contact flags (0/1) of one ankle joint.
std::vector<std::uint8_t> foot_contacts(const double* positions, int frames, int joints, int ankle, double floor,
                                        double fps, double leg_length, const ContactOptions& options, int up = 1);

// Contact intervals [first, last] (inclusive) of a flag sequence.
std::vector<std::pair<int, int>> contact_intervals(const std::vector<std::uint8_t>& flags);


}  // namespace mp
