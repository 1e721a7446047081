#pragma once
// Motion quality measures, computed the same way on the crowd's output and on
// the library motion itself so the two can be compared (docs/runtime.md):
//   * step: max over joints of the frame-to-frame change of the joint's
//     position relative to the pelvis [m] (the pose change; the
//     character's travel is taken out so a pop is not hidden by walking speed).
//   * accel: max over body joints of |p(t) - 2 p(t-1) + p(t-2)| of world positions
//     [m per frame^2] (a pop of the whole body, root included, shows here).
//   * foot sliding: horizontal speed [m/s] of the foot joints while in contact
//     (height below the joint's floor level + contact_height and speed below
//     contact_speed).
// Junction frames of the output (a new connection starts, or the played
// source frame jumps) are measured apart; the source is measured only across
// frames that follow each other in the capture.
#include <cstdint>
#include <vector>

#include "library/patch.h"
#include "motion/quatf.h"

namespace mp {

// Counts in fixed-width bins, so merging (and percentiles) do not depend on
// the order characters are measured in or on the number of threads.
struct Histogram {
  double bin = 1e-4;          // bin width
  std::vector<std::int64_t> counts;
  std::int64_t total = 0;
  std::int64_t sum_nano = 0;  // sum of the values in 1e-9 units: exact, so merging order never matters
  double max = 0;

  Histogram() = default;
  Histogram(double bin_width, int bins) : bin(bin_width), counts(static_cast<size_t>(bins) + 1, 0) {}
  void add(double v);
  void merge(const Histogram& o);
  double percentile(double q) const;  // upper edge of the bin holding quantile q in [0, 1]
  double mean() const { return total ? 1e-9 * static_cast<double>(sum_nano) / static_cast<double>(total) : 0.0; }
};

struct MeasureParams {
  double contact_height = 0.03;  // [m, > 0] above a foot joint's floor level (its 5th height percentile)
  double contact_speed = 1.0;    // [m/s, > 0] faster = swing, not contact
};

// Feet and the rest of what the measures need from the skeleton.
struct MeasureSetup {
  double fps = 30;
  std::vector<int> parents;
  int pelvis = 0;                  // Skeleton::pelvis(): poses are measured relative to it
  std::vector<int> body;           // the pelvis and its descendants (joints above it carry no body)
  std::vector<rt::V3> offsets;     // rest offsets, metres, skeleton frames
  std::vector<int> feet;           // joints measured for sliding
  std::vector<float> foot_floor;   // their floor level [m]
  MeasureParams params;
};

// Feet = leaf joints whose median height over the library motion is below
// 20 % of the tallest joint's median height; floor = 5th percentile height.
MeasureSetup make_measure_setup(const LibraryMotion& motion, const MeasureParams& params);

// Forward kinematics: root world pose + local rotations -> world positions.
// `scratch` holds J world rotations.
void world_positions(const MeasureSetup& m, rt::V3 root_pos, const float* rotations /* J x 4, joint 0 world */,
                     rt::V3* out, rt::Q4* scratch);

struct MotionStats {
  Histogram step{1e-4, 5000}, accel{1e-4, 5000};       // up to 0.5 m
  Histogram slide{1e-3, 5000};                        // m/s, up to 5 m/s
  std::int64_t contact_frames = 0;
  std::int64_t frames = 0;  // frames pushed (a character's output frames in its kind)
  void merge(const MotionStats& o);
};

// Motion statistics are kept per kind of segment too: 0 tile connections, 1
// bridges in and out, 2 prop patch connections, 3 connections of transition
// tiles (frames also counted in 0: a transition tile is a floor tile).
constexpr int kMotionKinds = 4;
constexpr int kTileKind = 0, kBridgeKind = 1, kPatchKind = 2, kTransitionKind = 3;

// A stream of frames of one character: keeps the two previous frames.
class Meter {
 public:
  explicit Meter(const MeasureSetup* m = nullptr) : m_(m) {}
  void reset() { have_ = 0; pending_ = false; }
  // `junction` = this frame starts a connection or follows a jump; the
  // output records step/accel only there, the source everywhere except there.
  // `also` and `also2` (may be null) receive the same samples (e.g. prop
  // frames apart, frames per segment kind).
  void push(const rt::V3* positions, bool junction, bool junctions_only, MotionStats& stats, MotionStats* also = nullptr,
            MotionStats* also2 = nullptr);
  std::vector<rt::V3>& buffer() { return cur_; }
  // Heap memory the frames kept take (for Crowd::bytes_per_character).
  std::size_t held_bytes() const { return (p1_.capacity() + p2_.capacity() + cur_.capacity()) * sizeof(rt::V3); }

 private:
  const MeasureSetup* m_;
  std::vector<rt::V3> p1_, p2_, cur_;
  int have_ = 0;
  bool pending_ = false;
  double pending_accel_ = 0;
};

// The library motion as its connections play it (unsmoothed, each in its own
// tile frame), measured across consecutive capture frames only. At most
// `max_connections` connections, evenly spread over the library.
MotionStats measure_source(const Library& lib, const MeasureSetup& m, int max_connections = 3000);
// The same over the connections of `patches` only (indices into lib.patches,
// each at most once; e.g. the prop takes a layout's props play).
MotionStats measure_source(const Library& lib, const MeasureSetup& m, const std::vector<int>& patches,
                           int max_connections = 3000);

// The yardstick of junctions that join two motions (a bridge's walk and the
// prop take it meets): per measure the larger p99.9 of the two sources. At a
// junction the output continues the arriving motion (crowd_synthesis.cpp),
// so its step there is that motion's own, and a run-up arriving at a bridge
// shows the take's speed, not a pop (docs/runtime.md, Statistics).
struct JoinedSource {
  double step_p999 = 0, accel_p999 = 0;
};
JoinedSource joined_source(const MotionStats& a, const MotionStats& b);

}  // namespace mp
