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
  std::vector<std::uint8_t> contact;  // library frames x legs: 1 = planted
  std::vector<int> fk_joints;         // joint 0 down to every leg's toe, parents first (all the lock reads)
  float release_step = 1;             // weight lost per output frame on release
  float max_drift = 0.3f;             // [leg lengths]
  bool planted(int frame, size_t leg) const {
    const size_t i = static_cast<size_t>(frame) * legs.size() + leg;
    return frame >= 0 && i < contact.size() && contact[i];
  }
};

// Legs above the measure setup's feet (the two longest consecutive bones
// below the pelvis on the way to each foot), their contacts per library
// frame. Not enabled when the skeleton has no such legs.
FootLockSetup make_foot_lock(const Library& lib, const MeasureSetup& m, const FootLockParams& p);

// Per character and leg.
struct LegLock {
  rt::V3 lock;             // world position the ankle is held at
  float yaw = 0;           // world heading of the ankle -> toe direction held
  float weight = 0;        // 1 = held, fading to 0 after release
  std::uint8_t held = 0;   // locked in the current contact
  std::uint8_t wait = 0;   // released by drift: no new lock until this contact ends
};

// World positions and rotations of fl.fk_joints only (the rest of `pos` and
// `world` untouched): what lock_feet reads, at a fraction of a whole pose's FK.
void leg_positions(const FootLockSetup& fl, const MeasureSetup& m, rt::V3 root_pos, const float* rotations,
                   rt::V3* pos, rt::Q4* world);

// True when some leg of this frame needs the IK (a contact or a fading release).
bool feet_need_lock(const FootLockSetup& fl, const std::vector<LegLock>& st, int frame);

// Locks the feet of one output frame in place: `pos` and `world` are the
// world positions and rotations of `rotations` (J x 4, joint 0 world, the
// unlocked pose); the legs' local rotations are rewritten. Returns the
// number of legs changed.
int lock_feet(const FootLockSetup& fl, const MeasureSetup& m, std::vector<LegLock>& st, int frame, const rt::V3* pos,
              const rt::Q4* world, float* rotations);

}  // namespace mp
