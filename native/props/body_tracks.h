#pragma once
// Per-frame body quantities that prop patches are built from, for any
// skeleton (native or retargeted): the pelvis ground path, its facing and
// travel headings, and the two feet (their lowest point, whether it is still).
// Nothing here knows which prop the take shows.
#include <vector>

#include "motion/database.h"

namespace mp::props {

struct TrackOptions {
  // A foot is "still" (a candidate contact) while its lowest point moves
  // slower than this [m/s] [Limit: > 0]. 0.35 m/s separates planted feet
  // from swing feet at 30-120 fps.
  double still_speed = 0.35;
  // Below this pelvis ground speed the travel heading falls back to the
  // facing heading [m/s] [Limit: >= 0].
  double travel_min_speed = 0.15;
  // Half-width of the central difference used for velocities [s] [Limit: > 0].
  double velocity_window = 1.0 / 15.0;
};

struct BodyTracks {
  int frames = 0;
  double fps = 0;
  int pelvis = 0;                    // joint that carries the locomotion (see locomotion_joint)
  std::vector<int> foot_joints[2];   // joints that form each foot
  int leg_roots[2] = {-1, -1};       // top joint of each leg (thighs)
  std::vector<double> pelvis_pos;    // frames x 3, Blender world axes [m]
  std::vector<double> facing;        // frames: pelvis facing heading [rad]
  std::vector<double> travel;        // frames: ground travel direction [rad] (facing when slow)
  std::vector<double> speed;         // frames: pelvis ground speed [m/s]
  std::vector<double> foot_low;      // frames x 2 x 3: lowest point of each foot [m]
  std::vector<unsigned char> still;  // frames x 2: foot lowest point is still
  std::vector<int> take_of;          // frames: take index

  const double* pelvis_at(int f) const { return &pelvis_pos[3 * static_cast<size_t>(f)]; }
  const double* foot_at(int f, int side) const { return &foot_low[(2 * static_cast<size_t>(f) + side) * 3]; }
  bool is_still(int f, int side) const { return still[2 * static_cast<size_t>(f) + side] != 0; }
};

// The joint carrying the trajectory: Skeleton::pelvis(), the definition the
// tile builder uses, so prop portals and tile portals compare directly.
inline int locomotion_joint(const Skeleton& skeleton) { return skeleton.pelvis(); }

// 1 for the joints of the body: the locomotion joint and everything below
// it. Joints above it are no body part (Bandai's joint_Root stays on the
// floor at the origin while Hips walks away), so checks against a prop's
// solids skip them.
std::vector<char> body_joints(const Skeleton& skeleton);

// World positions (frames x joints x 3, Z up) must come from
// forward_kinematics_all(db, true, ...); pass them when the caller has them.
BodyTracks body_tracks(const Database& db, const TrackOptions& options = {},
                       const std::vector<double>* world_positions = nullptr);

}  // namespace mp::props
