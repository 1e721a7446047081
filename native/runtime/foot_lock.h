#pragma once
// Foot contact locking in the crowd's output (docs/runtime.md, "Foot
// locking"): each planted foot is held at its world position while the
// played library frame has that foot in contact, across junctions, path
// edits and blending, by the two-bone leg IK (motion/two_bone_ik.h); on
// release the goal fades back to the unlocked ankle.
//
// Contacts are computed once, on load, from the library motion as its
// connections play it (deterministic; nothing is stored in the file).
#include <cstdint>
#include <vector>

#include "library/patch.h"
#include "runtime/measure.h"
#include "motion/quatf.h"

namespace mp {

struct FootLockParams {
  bool enabled = true;
  double release = 0.15;           // [s, >= 0] the goal fades back to the free ankle over this time
  double height_tolerance = 0.06;  // [leg lengths] ankle at most this far above its standing height ...
  double speed_threshold = 0.5;    // [leg lengths / s] ... and slower than this horizontally = contact
  double min_duration = 0.05;      // [s] shorter contacts are dropped
  double max_drift = 0.3;          // [leg lengths] a lock the body has left this far behind is released
  double toe_height_tolerance = 0.03;  // [leg lengths] the toe's contact (heel off): at most this far above its standing height
  double start_speed = 1.0;        // [leg lengths / s] a lock starts only where the shown ankle moves slower than this
};

// One leg: hip (thigh joint), knee (shin joint), ankle (the locked joint).
struct Leg {
  int hip = -1, knee = -1, ankle = -1;
  int toe = -1;            // the foot joint below the ankle (its heading is held too), -1 = none
  float length = 0;        // thigh + shin [m]
  rt::V3 hinge{1, 0, 0};   // knee axis in the hip joint's frame (IK fallback for a straight leg)
};

struct FootLockSetup {
  bool enabled = false;
  std::vector<Leg> legs;
  // Library frames x legs: kAnkle = the ankle planted (the heel down), kToe =
  // only the toe planted (heel off, or landing on the toes), 0 = free.
  std::vector<std::uint8_t> contact;
  // What the lock reads, parents first: the joints on every leg's way from
  // joint 0 (trunk), then per leg the rest of its way down to its toe.
  std::vector<int> trunk;
  std::vector<std::vector<int>> leg_joints;
  std::vector<std::vector<int>> pelvis_to_ankle;  // per leg: the joints below the pelvis down to the ankle, parents first
  std::vector<float> offsets4;                    // J x 4: the skeleton's offsets as (x, y, z, 0), for four-lane loads
  float release_step = 1;             // weight lost per output frame on release (the shortest release)
  float release_reach = 0.02f;        // [leg lengths] releases farther than this last longer (~ sqrt(distance))
  float max_drift = 0.3f;             // [leg lengths]
  float start_step = 0;               // [leg lengths per output frame] a faster shown ankle starts no lock (0 = no limit)
  static constexpr std::uint8_t kAnkle = 1, kToe = 2;
  std::uint8_t plant(int frame, size_t leg) const {
    const size_t i = static_cast<size_t>(frame) * legs.size() + leg;
    return frame >= 0 && i < contact.size() ? contact[i] : 0;
  }
  bool planted(int frame, size_t leg) const { return plant(frame, leg) == kAnkle; }
  // A library frame's contacts of all legs (legs.size() values; nullptr
  // outside the library: none planted), looked up once per output frame.
  const std::uint8_t* plants(int frame) const {
    const size_t i = static_cast<size_t>(frame) * legs.size();
    return frame >= 0 && i < contact.size() ? &contact[i] : nullptr;
  }
};

// Legs above the measure setup's feet (the two longest consecutive bones
// below the pelvis on the way to each foot), their contacts per library
// frame. Not enabled when the skeleton has no such legs.
FootLockSetup make_foot_lock(const Library& lib, const MeasureSetup& m, const FootLockParams& p);

// Per character and leg.
struct LegLock {
  // Held: the world position held, the ankle's (kind kAnkle) or the toe's
  // (kToe). Releasing: the ankle's offset from its free place at the release.
  rt::V3 lock;
  float dir_x = 1, dir_y = 0;   // held: world heading of the ankle -> toe direction (unit)
  float turn_w = 1, turn_z = 0; // releasing: the foot's turn about the vertical at the release (a yaw quaternion)
  float weight = 0;        // 1 = held, fading to 0 after release
  float release_step = 0;  // weight lost per output frame in this release (slower when the foot is far from its free place)
  std::uint8_t held = 0;   // locked in the current contact
  std::uint8_t kind = 0;   // which point is held (FootLockSetup::kAnkle / kToe)
  std::uint8_t wait = 0;   // released by drift or reach: no new lock until this contact ends
  bool active(bool planted) const { return planted || held || weight > 0; }
};

// World positions and rotations of the trunk and of the legs that are
// planted or still held this frame (the rest of `pos` and `world` untouched;
// a toe's rotation is not needed): what lock_feet reads, at a fraction of a
// whole pose's FK.
void leg_positions(const FootLockSetup& fl, const MeasureSetup& m, const std::vector<LegLock>& st, int frame,
                   rt::V3 root_pos, const float* rotations, rt::V3* pos, rt::Q4* world);

// True when some leg of this frame needs the IK (a contact or a fading release).
bool feet_need_lock(const FootLockSetup& fl, const std::vector<LegLock>& st, int frame);

// The previous output frame's unlocked pose from the pelvis down (the
// synthesis' blending state): `rotations` J x 4 local but slot 0 = the
// pelvis's world rotation, `pelvis` its world position. Where a lock would
// start, the shown ankle's speed is taken from it: at a junction the blend
// offset can carry a planted source foot fast, and holding it at once would
// stop it within a frame (a pop).
struct PrevPose {
  const float* rotations = nullptr;  // nullptr: no previous frame (a lock starts at once)
  rt::V3 pelvis;
};

// Locks the feet of one output frame in place: `pos` and `world` are the
// world positions and rotations of `rotations` (J x 4, joint 0 world, the
// unlocked pose); the legs' local rotations are rewritten. Returns the
// number of legs changed.
int lock_feet(const FootLockSetup& fl, const MeasureSetup& m, std::vector<LegLock>& st, int frame, const rt::V3* pos,
              const rt::Q4* world, float* rotations, const PrevPose& prev = PrevPose{});

// One leg in four consecutive frames of a character, a frame per lane (rows
// of four floats, one per frame: columns, so the four-lane forms read them
// without transposes): its joints' world transforms from the FK, then the
// lock's goal and the frames whose IK it moves.
struct LegLanes {
  alignas(16) float hip[3][4], knee[3][4], ankle[3][4], toe[3][4];    // world positions x, y, z
  alignas(16) float parent[4][4], thigh[4][4], shin[4][4], foot[4][4];  // world rotations w, x, y, z of the hip's parent, hip, knee, ankle
  alignas(16) float goal[3][4], turn_w[4], turn_z[4];  // the ankle's goal and the foot's turn about the vertical
  int solve = 0;  // bit i: frame i's leg is moved
};

// What lock_feet4 works in, per thread (the lanes of each leg; without SSE,
// one frame's FK).
struct LockScratch {
  LockScratch(int joints, size_t legs);
  std::vector<LegLanes> legs;
  std::vector<std::uint8_t> needed;
  std::vector<rt::V3> pos;
  std::vector<rt::Q4> world;
};

// lock_feet of n (1..4) consecutive output frames of one character at once
// (frame i: library frame frames[i], its row rows[i], joint 0 at roots[i],
// prev[i]): the legs' FK a frame per lane, the lock's state frame by frame,
// then each leg's IK and output rotations of the four frames at once. The
// same bits as lock_feet frame by frame (leg_positions first, skipping the
// frames where feet_need_lock is false). Returns the number of legs changed.
int lock_feet4(const FootLockSetup& fl, const MeasureSetup& m, std::vector<LegLock>& st, const int* frames, int n,
               float* const* rows, const rt::V3* roots, const PrevPose* prev, LockScratch& scratch);

}  // namespace mp
