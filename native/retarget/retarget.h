#pragma once
// Retargeting a motion database onto another humanoid skeleton.
//
// Both skeletons are BVH-style: identity local rotations are the rest pose
// given by the offsets (world-aligned rest). For every humanoid role a rest
// "bone frame" is built per skeleton: primary axis = the bone's rest
// direction (towards the next role joint along its chain), secondary = the
// body's forward axis (left for feet and toes), or, for thighs, shins, upper
// arms and forearms, the flexion axis of the knee/elbow measured in the
// motion (so a rig whose rest pose is twisted, like Bandai Namco's right leg,
// still gets anatomical twist). A retargeted bone's world rotation is the
// source bone frame carried by the source motion, re-expressed in the target's
// rest frame: R_t = R_s * F_s * F_t^T, so every retargeted bone points where the
// source bone points, whatever the rest poses (T/A pose, X- or Y-along-bone).
// Spine and neck chains of different lengths are matched by arc length: each
// target chain joint takes the source bone frame at the same fraction of the
// pelvis->chest (chest->head) path, slerped between source joints.
// Unmapped target joints keep their rest pose relative to their parent, or
// copy the local rotation of a same-named source joint (fingers of one family).
// Root: the target pelvis follows the source pelvis scaled by the leg-length
// ratio; the result is shifted so that the target's detected floor is at 0.
#include <array>
#include <string>
#include <vector>

#include "motion/database.h"
#include "retarget/foot_contacts.h"
#include "retarget/humanoid.h"

namespace mp {

struct RetargetOptions {
  bool hinge_twist = true;     // knee/elbow twist from the motion's flexion axis (else rest forward)
  // Twist of the other bones (pelvis, spine, neck, head, clavicles, hands,
  // feet) from each side's motion (body forward seen in the joint's frame),
  // when the target has a motion; else from the rest poses.
  bool motion_twist = true;
  bool place_on_floor = true;  // shift each take so that the target's detected floor is at height 0
  bool foot_ik = false;        // two-bone leg IK holding planted feet (contacts from the source)
  ContactOptions contacts;
  int threads = 0;             // 0 = hardware concurrency
};

// What one retarget call did (for reports and the library's build_info).
struct RetargetInfo {
  double leg_ratio = 1.0;                 // target leg length / source leg length
  std::vector<double> source_floor;       // per take, source units, vertical (Y) axis
  std::vector<double> floor_shift;        // per take, applied to the target root [target units]
  std::vector<std::string> pairs;         // "target_joint <- source_joint (role)"
  std::vector<std::string> unmapped_target;  // target joints left at rest (or copied by name)
  std::vector<std::string> unmapped_source;  // source joints no role uses
  std::vector<std::string> doubtful;      // from both humanoid maps and the twist estimate
  int ik_frames = 0;                      // frames where the leg IK changed a leg
};

// A target: its skeleton (rest offsets, in the units wanted for the output),
// its humanoid map, the position rule for writing BVH, and optionally its own
// motion (used only to measure the target's knee/elbow twist convention).
struct RetargetTarget {
  Skeleton skeleton;
  HumanoidMap map;
  PositionMode position_mode = PositionMode::Replace;
  const Database* motion = nullptr;
};

// Bone frames of one side's humanoid roles after the twist measurements
// (the rest frames of make_frames with their secondary axes from the motion).
struct RoleTwist {
  Quat pelvis = Quat::Identity(), head = Quat::Identity();
  std::vector<Quat> axial;  // pelvis, spine..., chest, neck..., head (the last is unused)
  std::array<std::array<Quat, kLimbRoleCount>, 2> limb{};
};

// What retargeting measures in motion rather than reads from the skeletons:
// the knee/elbow flexion axes and body-forward twists of both sides, and
// which unmapped target joints the motion moves. Measured once in a
// reference motion (a library's motion, for the crowds it makes) and reused
// for every batch, so a retargeted character does not depend on which other
// characters were retargeted with it.
struct RetargetCalibration {
  Skeleton source_skeleton, target_skeleton;  // what it was measured on (a call must match them)
  HumanoidMap source_map, target_map;
  bool hinge_twist = true, motion_twist = true;
  RoleTwist source, target;
  std::vector<char> target_moving;        // per target joint: a role, or its local rotation leaves rest
  std::vector<std::string> doubtful;      // notes of the twist measurements
  int reference_frames = 0;
};

// Measure the twists of `reference` (on the source skeleton, map `source_map`)
// retargeted onto `target` with `options` (hinge_twist, motion_twist).
RetargetCalibration calibrate_retarget(const Database& reference, const HumanoidMap& source_map,
                                       const RetargetTarget& target, const RetargetOptions& options = {});

// Retarget every take of `source` (humanoid map `source_map`) onto `target`.
// Output: a Database on the target skeleton with the source's frame rate and
// takes. With `calibration` (made for the same skeletons, maps and twist
// options) the twists are its, not measured in `source`: then every take's
// result depends only on that take. Throws mp::Error (nothing changed) on
// invalid maps or a calibration that does not fit.
Database retarget(const Database& source, const HumanoidMap& source_map, const RetargetTarget& target,
                  const RetargetOptions& options = {}, RetargetInfo* info = nullptr,
                  const RetargetCalibration* calibration = nullptr);

// Rest positions (identity rotations) of every joint, file axes.
std::vector<Vec3> rest_positions(const Skeleton& skeleton);

// Mean thigh + shin rest length of the two legs.
double leg_length(const Skeleton& skeleton, const HumanoidMap& map);

}  // namespace mp
