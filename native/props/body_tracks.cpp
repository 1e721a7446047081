#include "props/body_tracks.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"

namespace mp::props {

namespace {

std::vector<int> ancestors(const Skeleton& s, int j) {
  std::vector<int> out;
  for (; j >= 0; j = s.joints[j].parent) out.push_back(j);
  return out;
}

// Feet = joints that hang, in median, more than 75 % of the deepest joint's
// distance below the locomotion joint; split into two by the children of
// their lowest common ancestor (the two legs).
void find_feet(const Skeleton& s, const std::vector<double>& pos, int frames, int pelvis, std::vector<int> feet[2],
               int leg_roots[2]) {
  const int J = s.size();
  std::vector<double> depth(J, 0.0), buf(frames);
  for (int j = 0; j < J; ++j) {
    for (int f = 0; f < frames; ++f)
      buf[f] = pos[(static_cast<size_t>(f) * J + pelvis) * 3 + 2] - pos[(static_cast<size_t>(f) * J + j) * 3 + 2];
    std::nth_element(buf.begin(), buf.begin() + frames / 2, buf.end());
    depth[j] = buf[frames / 2];
  }
  // A joint above the pelvis in the hierarchy is never a foot, even when it
  // hangs low: Bandai's joint_Root stays on the floor at the origin while
  // Hips walks away (and a retarget onto that skeleton keeps it there).
  for (int j : ancestors(s, pelvis)) depth[j] = 0.0;
  const double deepest = *std::max_element(depth.begin(), depth.end());
  require(deepest > 0.2, "body tracks: no joint hangs below the pelvis by more than 0.2 m: cannot find the feet");
  std::vector<int> low;
  for (int j = 0; j < J; ++j)
    if (depth[j] > 0.75 * deepest) low.push_back(j);
  // Lowest common ancestor of all foot joints.
  std::vector<int> common = ancestors(s, low[0]);
  for (int j : low) {
    auto a = ancestors(s, j);
    std::vector<int> keep;
    for (int c : common)
      if (std::find(a.begin(), a.end(), c) != a.end()) keep.push_back(c);
    common = keep;
  }
  require(!common.empty(), "body tracks: foot joints share no ancestor");
  const int lca = common.front();
  std::vector<int> branch_of(J, -1);
  std::vector<int> branches;
  for (int j : low) {
    int b = j;
    while (b >= 0 && s.joints[b].parent != lca) b = s.joints[b].parent;
    if (b < 0 || b == lca) continue;
    if (std::find(branches.begin(), branches.end(), b) == branches.end()) branches.push_back(b);
    branch_of[j] = b;
  }
  require(branches.size() == 2, "body tracks: expected two legs below joint '" + s.joints[lca].name + "', found " +
                                    std::to_string(branches.size()));
  leg_roots[0] = branches[0];
  leg_roots[1] = branches[1];
  for (int j : low) {
    if (branch_of[j] == branches[0]) feet[0].push_back(j);
    if (branch_of[j] == branches[1]) feet[1].push_back(j);
  }
}

// World positions frames x joints x 3.
struct WorldPositions {
  const std::vector<double>& P;
  int J;
  const double* at(int f, int j) const { return &P[(static_cast<size_t>(f) * J + j) * 3]; }
};

// Frame g clamped into the take of frame f (the whole database when it has no takes).
int clamp_to_take(const Database& db, const BodyTracks& t, int f, int g) {
  const Take& tk = db.takes.empty() ? Take{"", 0, t.frames} : db.takes[t.take_of[f]];
  return std::clamp(g, tk.first_frame, tk.first_frame + tk.frame_count - 1);
}

// Pelvis ground velocity by central differences inside each take, and its speed.
void pelvis_velocity(const Database& db, const WorldPositions& w, const TrackOptions& o, BodyTracks& t,
                     std::vector<double>& vx, std::vector<double>& vy) {
  const int F = t.frames;
  const int win = std::max(1, static_cast<int>(std::lround(o.velocity_window * db.fps)));
  vx.assign(F, 0);
  vy.assign(F, 0);
  t.speed.resize(F);
  for (int f = 0; f < F; ++f) {
    const int a = clamp_to_take(db, t, f, f - win), b = clamp_to_take(db, t, f, f + win);
    const double dt = std::max(1, b - a) / db.fps;
    vx[f] = (w.at(b, t.pelvis)[0] - w.at(a, t.pelvis)[0]) / dt;
    vy[f] = (w.at(b, t.pelvis)[1] - w.at(a, t.pelvis)[1]) / dt;
    t.speed[f] = std::hypot(vx[f], vy[f]);
  }
}

// Facing: perpendicular to the line between the two legs' top joints;
// the sign that agrees with the travel direction over the whole take set.
void facing_and_travel(const WorldPositions& w, const TrackOptions& o, const std::vector<double>& vx,
                       const std::vector<double>& vy, BodyTracks& t) {
  const int F = t.frames;
  const int top0 = t.leg_roots[0], top1 = t.leg_roots[1];
  std::vector<double> fx(F), fy(F);
  double agree = 0;
  for (int f = 0; f < F; ++f) {
    const double lx = w.at(f, top0)[0] - w.at(f, top1)[0], ly = w.at(f, top0)[1] - w.at(f, top1)[1];
    fx[f] = -ly;  // up x lateral
    fy[f] = lx;
    agree += fx[f] * vx[f] + fy[f] * vy[f];
  }
  const double sign = agree >= 0 ? 1.0 : -1.0;
  t.facing.resize(F);
  t.travel.resize(F);
  for (int f = 0; f < F; ++f) {
    t.facing[f] = std::atan2(sign * fy[f], sign * fx[f]);
    t.travel[f] = t.speed[f] >= o.travel_min_speed ? std::atan2(vy[f], vx[f]) : t.facing[f];
  }
}

// Feet: lowest joint of each foot, and whether it is still.
void foot_tracks(const Database& db, const WorldPositions& w, const TrackOptions& o, BodyTracks& t) {
  const int F = t.frames;
  t.foot_low.resize(static_cast<size_t>(F) * 6);
  for (int f = 0; f < F; ++f)
    for (int side = 0; side < 2; ++side) {
      int best = t.foot_joints[side].front();
      for (int j : t.foot_joints[side])
        if (w.at(f, j)[2] < w.at(f, best)[2]) best = j;
      for (int k = 0; k < 3; ++k) t.foot_low[(2 * static_cast<size_t>(f) + side) * 3 + k] = w.at(f, best)[k];
    }
  t.still.assign(2 * static_cast<size_t>(F), 0);
  for (int f = 0; f < F; ++f)
    for (int side = 0; side < 2; ++side) {
      const int a = clamp_to_take(db, t, f, f - 1), b = clamp_to_take(db, t, f, f + 1);
      const double* pa = t.foot_at(a, side);
      const double* pb = t.foot_at(b, side);
      const double d = std::sqrt((pb[0] - pa[0]) * (pb[0] - pa[0]) + (pb[1] - pa[1]) * (pb[1] - pa[1]) +
                                 (pb[2] - pa[2]) * (pb[2] - pa[2]));
      const double v = d / (std::max(1, b - a) / db.fps);
      t.still[2 * static_cast<size_t>(f) + side] = v < o.still_speed ? 1 : 0;
    }
}

}  // namespace

std::vector<char> body_joints(const Skeleton& s) {
  const int pelvis = locomotion_joint(s);
  std::vector<char> out(static_cast<size_t>(s.size()), 0);
  for (int j = 0; j < s.size(); ++j)
    for (int a = j; a >= 0; a = s.joints[a].parent)
      if (a == pelvis) out[static_cast<size_t>(j)] = 1;
  return out;
}

BodyTracks body_tracks(const Database& db, const TrackOptions& o, const std::vector<double>* world_positions) {
  require(o.still_speed > 0 && o.travel_min_speed >= 0 && o.velocity_window > 0,
          "body tracks: still_speed and velocity_window must be > 0, travel_min_speed >= 0");
  const int F = db.frame_count(), J = db.joint_count();
  require(F >= 3, "body tracks: need at least 3 frames, got " + std::to_string(F));
  std::vector<double> own;
  if (!world_positions) {
    own.resize(static_cast<size_t>(F) * J * 3);
    forward_kinematics_all(db, true, own.data(), nullptr);
    world_positions = &own;
  }
  const auto& P = *world_positions;
  require(P.size() == static_cast<size_t>(F) * J * 3, "body tracks: world positions have the wrong size");
  const WorldPositions w{P, J};

  BodyTracks t;
  t.frames = F;
  t.fps = db.fps;
  t.pelvis = locomotion_joint(db.skeleton);
  find_feet(db.skeleton, P, F, t.pelvis, t.foot_joints, t.leg_roots);
  t.take_of.resize(F);
  for (size_t k = 0; k < db.takes.size(); ++k)
    for (int f = db.takes[k].first_frame; f < db.takes[k].first_frame + db.takes[k].frame_count; ++f)
      t.take_of[f] = static_cast<int>(k);
  t.pelvis_pos.resize(3 * static_cast<size_t>(F));
  for (int f = 0; f < F; ++f)
    for (int k = 0; k < 3; ++k) t.pelvis_pos[3 * static_cast<size_t>(f) + k] = w.at(f, t.pelvis)[k];
  std::vector<double> vx, vy;
  pelvis_velocity(db, w, o, t, vx, vy);
  facing_and_travel(w, o, vx, vy, t);
  foot_tracks(db, w, o, t);
  return t;
}

}  // namespace mp::props
