#pragma once
// Pose synthesis for a Crowd (phase 2 of Crowd::step, crowd.h): every output
// frame of every character from the segments it played in the step's
// window, with the discontinuities smoothed away (crowd_synthesis.cpp says
// how), and the output's motion statistics.
//
// Holds per posed character its blending state (one heap block each), so a
// range of characters can be synthesised on its own thread.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "library/floor_root.h"
#include "library/patch.h"
#include "runtime/blend_window.h"
#include "runtime/crowd_avoidance.h"
#include "runtime/foot_lock.h"
#include "runtime/measure.h"
#include "runtime/world.h"

namespace mp {

// Motion statistics of one run (merged in character-range order): all
// frames, frames in bridges and prop patches, per segment kind (measure.h
// kMotionKinds), and the same before foot locking (only while it is on).
struct SynthesisStats {
  MotionStats all, props, kind[kMotionKinds];
  MotionStats unlocked, unlocked_kind[kMotionKinds];
  std::int64_t jumps = 0, locked_leg_frames = 0;
  void merge(const SynthesisStats& o);
};

class PoseSynthesis {
 public:
  // `lib` (its motion checked) outlives this; halflife [s, >= 0] of the
  // decaying offsets, 0 = no smoothing; measure: also the motion statistics;
  // foot_lock: planted feet held in place (foot_lock.h).
  PoseSynthesis(const Library& lib, const MeasureParams& measure_params, int characters, double halflife, bool measure,
                const FootLockParams& foot_lock = FootLockParams{});
  // Blends point at setup(): never copied or moved.
  PoseSynthesis(const PoseSynthesis&) = delete;
  PoseSynthesis& operator=(const PoseSynthesis&) = delete;
  ~PoseSynthesis();

  const MeasureSetup& setup() const { return setup_; }
  const FootLockSetup& foot_lock() const { return lock_; }

  // Output rows [r0, r1) over frames [t0, t0 + frames): row r is character
  // ks[r] (ks null: character r); window[k] lists the segments character k
  // played (the first one started at or before t0). rotations: rows x
  // frames x joints x 4, roots: rows x frames x 3 (either may be null).
  // Statistics go to `stats` (jumps counts source frame jumps inside
  // segments); they are exact sums, so any split of the rows over threads
  // gives the same totals.
  void run(const World& w, const std::vector<std::vector<CrowdSegment>>& window, const std::int32_t* ks, int r0,
           int r1, std::int64_t t0, int frames, float* rotations, float* roots, SynthesisStats& stats);
  // No synthesis this step: every character restarts its blending (its state is freed).
  void restart();
  // Character k was not synthesised this step: it restarts its blending and
  // its state is freed (allocated again when it is next synthesised).
  void restart(int k);
  // Library motion frame character k played at the last output frame (-2 before any).
  std::int32_t played_frame(int k) const;
  // Bytes held for all characters (Crowd::bytes_per_character).
  std::size_t held_bytes() const;

 private:
  struct Blend;
  struct Scratch;
  // Chain rotation C and pelvis position d in joint 0's frame, from local rotations q.
  void chain_of(const float* q, rt::Q4& C, rt::V3& d) const;
  // Source pose as blended: slot 0 = pelvis world rotation, root = pelvis world position.
  void to_pelvis(float* q, rt::V3& root) const;
  // Source pose of one sample: joint rotations with joint 0 in world space, and root position.
  void source_pose(const SampleSpan& sp, const RootSample& rs, float* q, rt::V3& root) const;
  // Starts the offsets at a discontinuity (junction or jump) of sample i;
  // prop: in a bridge or patch (its window chosen from the offset, blend_window.h).
  void start_offsets(Blend& b, Scratch& s, const SampleSpan& sp, int i, const rt::V3& root, bool prop) const;
  void decay_offsets(Blend& b) const;
  // Output (s.out) = source + offset, then joint 0 recovered (root: its
  // position); the blended pelvis pose is kept for the next frame.
  void blend_output(Blend& b, Scratch& s, const SampleSpan& sp, int i, bool discontinuous, rt::V3& root,
                    rt::Q4& pelvis_rot, rt::V3& pelvis_pos) const;
  void run_character(const World& w, const std::vector<CrowdSegment>& win, int k, int row, std::int64_t t0, int frames,
                     float* rotations, float* roots, SynthesisStats& stats, Scratch& s);
  // The planted feet of s.out held (s.pos / s.world: its unlocked FK; redone when a leg moved).
  void lock_output(Blend& b, Scratch& s, int frame, const rt::V3& root, bool have_fk, SynthesisStats& stats) const;
  // Keeps this frame for lock_kept (Scratch::lock_later): where it is, and the previous frame's unlocked pose.
  void keep_for_lock(const Blend& b, Scratch& s, int frame, const rt::V3& root) const;
  // The kept frames' planted feet held, in order (the same as lock_output frame by frame).
  void lock_kept(Blend& b, Scratch& s, SynthesisStats& stats) const;
  std::unique_ptr<Blend> make_blend() const;
  void remember(Blend& b, const Scratch& s, const rt::Q4& pelvis_rot, const rt::V3& pelvis_pos, int frame) const;
  float floor_root_turn(Blend& b, const SampleSpan& sp, int i, bool discontinuous) const;

  const Library* lib_;
  int J_;
  bool smooth_, measure_;
  float dt_;
  BlendWindow window_;  // how long each junction's offset lasts
  MeasureSetup setup_;
  FootLockSetup lock_;    // legs and their contacts per library frame
  FloorRoot floor_root_;  // joint 0 follows the character when it is a floor reference
  std::vector<std::int32_t> chain_;      // joints below joint 0 down to the pelvis (inclusive), top-down
  std::vector<std::uint8_t> on_chain_;
  std::vector<std::int32_t> blended_;          // the joints not on the chain: they take the offsets
  std::vector<std::int32_t> joints_;           // 0 .. J - 1
  std::vector<std::int32_t> prev_slots_;       // slot 0 and the legs below the pelvis: what a lock reads of the previous pose
  std::vector<std::unique_ptr<Blend>> blend_;  // per character, null while not posed
  std::vector<std::int32_t> played_;            // per character: library frame at the last output frame
};

}  // namespace mp
