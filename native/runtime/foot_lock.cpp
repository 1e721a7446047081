#include "runtime/foot_lock.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "motion/quatf_sse.h"
#include "motion/two_bone_ik.h"
#include "motion/two_bone_ik_lanes.h"

namespace mp {

using rt::Q4;
using rt::V3;

namespace {

using Vec3f = Eigen::Vector3f;
using Quatf = Eigen::Quaternionf;
inline Q4 to_f(const Quatf& q) { return {q.w(), q.x(), q.y(), q.z()}; }
inline V3 cross(V3 a, V3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }

// Per foot: the joints from below the pelvis down to it; the leg is the
// consecutive (hip, knee, ankle) whose two bones are longest (thigh and
// shin: extra hip joints, ankles, toes and end sites are shorter).
std::vector<Leg> find_legs(const MeasureSetup& m) {
  std::vector<Leg> legs;
  for (int foot : m.feet) {
    std::vector<int> chain;  // foot upwards, pelvis excluded
    int j = foot;
    while (j > 0 && j != m.pelvis) {
      chain.push_back(j);
      j = m.parents[static_cast<size_t>(j)];
    }
    if (j != m.pelvis) continue;  // not below the pelvis
    Leg best;
    float longest = 0;
    for (size_t i = 0; i + 2 < chain.size(); ++i) {
      const int ankle = chain[i], knee = chain[i + 1], hip = chain[i + 2];
      const float len = rt::length(m.offsets[static_cast<size_t>(ankle)]) + rt::length(m.offsets[static_cast<size_t>(knee)]);
      if (len > longest) {
        longest = len;
        best = Leg{hip, knee, ankle, ankle == foot ? -1 : foot, len, {1, 0, 0}};
      }
    }
    if (best.ankle < 0 || longest <= 0) continue;
    const bool seen = std::any_of(legs.begin(), legs.end(), [&](const Leg& l) { return l.ankle == best.ankle; });
    if (!seen) legs.push_back(best);
  }
  return legs;
}

// Ankle and toe positions in the pelvis ground frame (frames x legs each; a
// leg without a toe gets its ankle), and each leg's knee axis in its hip
// frame averaged over clearly bent frames.
struct LocalFeet {
  std::vector<V3> ankles, toes;
};

LocalFeet local_feet(const LibraryMotion& mo, const MeasureSetup& m, std::vector<Leg>& legs) {
  const int J = mo.skeleton.size(), F = mo.frame_count();
  const size_t L = legs.size();
  LocalFeet out{std::vector<V3>(static_cast<size_t>(F) * L), std::vector<V3>(static_cast<size_t>(F) * L)};
  std::vector<V3> pos(static_cast<size_t>(J));
  std::vector<Q4> world(static_cast<size_t>(J));
  std::vector<V3> hinge(L);
  for (int f = 0; f < F; ++f) {
    world_positions(m, rt::load_v(&mo.root_offsets[static_cast<size_t>(f) * 3]),
                    &mo.rotations[static_cast<size_t>(f) * static_cast<size_t>(J) * 4], pos.data(), world.data());
    for (size_t l = 0; l < L; ++l) {
      const Leg& g = legs[l];
      out.ankles[static_cast<size_t>(f) * L + l] = pos[static_cast<size_t>(g.ankle)];
      out.toes[static_cast<size_t>(f) * L + l] = pos[static_cast<size_t>(g.toe >= 0 ? g.toe : g.ankle)];
      const V3 u = pos[static_cast<size_t>(g.hip)] - pos[static_cast<size_t>(g.knee)];
      const V3 v = pos[static_cast<size_t>(g.ankle)] - pos[static_cast<size_t>(g.knee)];
      const V3 n = cross(u, v);
      const float s = rt::length(n);
      if (s > 0.17f * rt::length(u) * rt::length(v))  // bent by more than ~10 degrees
        hinge[l] = hinge[l] + rt::rotate(rt::conj(world[static_cast<size_t>(g.hip)]), n * (1.0f / s));
    }
  }
  for (size_t l = 0; l < L; ++l)
    if (rt::length(hinge[l]) > 1e-6f) legs[l].hinge = hinge[l] * (1.0f / rt::length(hinge[l]));
  return out;
}

// Horizontal world speed of each point (frames x legs, pelvis ground
// frame) per library frame [m/s], from the first place a connection plays
// the frame and its successor (else its predecessor); frames never played in
// order: infinite (never a contact).
std::vector<float> point_speeds(const Library& lib, const std::vector<V3>& local, size_t L) {
  const int F = lib.motion.frame_count();
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<float> fwd(static_cast<size_t>(F) * L, inf), bwd(static_cast<size_t>(F) * L, inf);
  std::vector<std::uint8_t> has_fwd(static_cast<size_t>(F), 0), has_bwd(static_cast<size_t>(F), 0);
  const float fps = static_cast<float>(lib.motion.fps);
  auto speeds = [&](const RootSample& a, const RootSample& b, float* dst) {
    const Q4 ya = rt::yaw_q(a.yaw), yb = rt::yaw_q(b.yaw);
    for (size_t l = 0; l < L; ++l) {
      const V3 pa = V3{a.x, a.y, 0} + rt::rotate(ya, local[static_cast<size_t>(a.frame) * L + l]);
      const V3 pb = V3{b.x, b.y, 0} + rt::rotate(yb, local[static_cast<size_t>(b.frame) * L + l]);
      dst[l] = std::hypot(pb.x - pa.x, pb.y - pa.y) * fps;
    }
  };
  for (const Patch& p : lib.patches)
    for (const Connection& cn : p.connections)
      for (int i = 0; i + 1 < cn.sample_count; ++i) {
        const RootSample& a = p.samples[static_cast<size_t>(cn.first_sample + i)];
        const RootSample& b = p.samples[static_cast<size_t>(cn.first_sample + i + 1)];
        if (b.frame != a.frame + 1 || a.frame < 0 || b.frame >= F) continue;
        if (!has_fwd[static_cast<size_t>(a.frame)]) {
          has_fwd[static_cast<size_t>(a.frame)] = 1;
          speeds(a, b, &fwd[static_cast<size_t>(a.frame) * L]);
        }
        if (!has_bwd[static_cast<size_t>(b.frame)]) {
          has_bwd[static_cast<size_t>(b.frame)] = 1;
          speeds(a, b, &bwd[static_cast<size_t>(b.frame) * L]);
        }
      }
  for (int f = 0; f < F; ++f)
    if (!has_fwd[static_cast<size_t>(f)])
      std::copy_n(&bwd[static_cast<size_t>(f) * L], L, &fwd[static_cast<size_t>(f) * L]);
  return fwd;
}

float percentile(std::vector<float> v, double q) {
  if (v.empty()) return 0;
  const size_t k = static_cast<size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

// Per leg: 1 where the point is low (above its standing height, the 10th
// percentile, by at most `tolerance` leg lengths) and slow, runs shorter than
// min_frames consecutive frames dropped.
std::vector<std::uint8_t> low_and_slow(const std::vector<Leg>& legs, const std::vector<V3>& local,
                                       const std::vector<float>& speed, int F, int min_frames, double tolerance,
                                       double speed_threshold) {
  const size_t L = legs.size();
  std::vector<std::uint8_t> flags(static_cast<size_t>(F) * L, 0);
  for (size_t l = 0; l < L; ++l) {
    std::vector<float> z(static_cast<size_t>(F));
    for (int f = 0; f < F; ++f) z[static_cast<size_t>(f)] = local[static_cast<size_t>(f) * L + l].z;
    const float standing = percentile(z, 0.10);
    const float leg = legs[l].length;
    auto flag = [&](int f) -> std::uint8_t& { return flags[static_cast<size_t>(f) * L + l]; };
    for (int f = 0; f < F; ++f)
      flag(f) = z[static_cast<size_t>(f)] <= standing + static_cast<float>(tolerance) * leg &&
                speed[static_cast<size_t>(f) * L + l] < static_cast<float>(speed_threshold) * leg;
    for (int f = 0; f < F;) {
      if (!flag(f)) {
        ++f;
        continue;
      }
      int e = f;
      while (e + 1 < F && flag(e + 1)) ++e;
      if (e - f + 1 < min_frames)
        for (int g = f; g <= e; ++g) flag(g) = 0;
      f = e + 1;
    }
  }
  return flags;
}

// Ankle contact = the ankle low and slow; else toe contact = the toe low (a
// tighter tolerance: a lifted toe must not be held in the air) and slow.
void detect_contacts(FootLockSetup& fl, const LocalFeet& local, const std::vector<float>& ankle_speed,
                     const std::vector<float>& toe_speed, int F, double fps, const FootLockParams& p) {
  const int min_frames = std::max(1, static_cast<int>(std::ceil(p.min_duration * fps - 1e-9)));
  fl.contact = low_and_slow(fl.legs, local.ankles, ankle_speed, F, min_frames, p.height_tolerance, p.speed_threshold);
  const std::vector<std::uint8_t> toe =
      low_and_slow(fl.legs, local.toes, toe_speed, F, min_frames, p.toe_height_tolerance, p.speed_threshold);
  const size_t L = fl.legs.size();
  for (size_t i = 0; i < fl.contact.size(); ++i)
    fl.contact[i] = fl.contact[i] ? FootLockSetup::kAnkle : toe[i] && fl.legs[i % L].toe >= 0 ? FootLockSetup::kToe : 0;
}

inline float smooth(float w) { return w * w * (3 - 2 * w); }

// The unlocked foot of one output frame: ankle, ankle -> toe vector, and
// the horizontal unit heading of that vector (none when the foot has no toe
// or points nearly straight down or up).
struct FreeFoot {
  V3 ankle, toe_offset;
  float fx = 1, fy = 0;
  bool heading = false;
};

inline FreeFoot free_foot(V3 ankle, bool has_toe, V3 toe) {
  FreeFoot f;
  f.ankle = ankle;
  if (!has_toe) return f;
  f.toe_offset = toe - f.ankle;
  const float h2 = f.toe_offset.x * f.toe_offset.x + f.toe_offset.y * f.toe_offset.y;
  if (h2 <= 0 || h2 < 1e-6f * rt::dot(f.toe_offset, f.toe_offset)) return f;
  const float r = 1 / std::sqrt(h2);
  f.fx = f.toe_offset.x * r;
  f.fy = f.toe_offset.y * r;
  f.heading = true;
  return f;
}

inline FreeFoot free_foot(const Leg& g, const V3* pos) {
  const V3 ankle = pos[static_cast<size_t>(g.ankle)];
  return free_foot(ankle, g.toe >= 0, g.toe >= 0 ? pos[static_cast<size_t>(g.toe)] : ankle);
}

// The turn about the vertical taking heading (fx, fy) to (hx, hy) (both
// unit), by the fraction w of its angle (normalised lerp from no turn: no
// trigonometric calls in the per-frame path).
inline Q4 heading_turn(float fx, float fy, float hx, float hy, float w) {
  float qw = 1 + fx * hx + fy * hy, qz = fx * hy - fy * hx;  // (1 + cos, sin) ~ the half-angle quaternion
  if (qw * qw + qz * qz < 1e-12f) {  // opposite headings: half a turn
    qw = 0;
    qz = 1;
  }
  const float n = 1 / std::sqrt(qw * qw + qz * qz);
  qw = 1 - w + w * qw * n;
  qz = w * qz * n;
  const float m = 1 / std::sqrt(qw * qw + qz * qz);
  return {qw * m, 0, 0, qz * m};
}

// A goal beyond kSoftReach of the leg's length (and beyond where the
// unlocked pose has the ankle) is drawn in softly, so the leg never locks
// straight: near full extension the knee moves fast for a small change of
// reach, and would pop when the lock lets go.
constexpr float kSoftReach = 0.985f;

V3 soft_goal(const Leg& g, V3 hip, V3 free, V3 goal) {
  const float d2 = rt::dot(goal - hip, goal - hip), free2 = rt::dot(free - hip, free - hip);
  const float start = kSoftReach * g.length;
  // Mostly the goal is no farther than the free ankle: decided from the
  // squares (sqrt is monotonic, so d2 <= free2 gives d <= d_free), the
  // roots only past that.
  if (d2 <= free2) return goal;
  const float d = std::sqrt(d2), d_free = std::sqrt(free2);
  if (d <= d_free || d <= start || d <= 0) return goal;
  const float span = (1 - kSoftReach) * g.length;
  const float soft = start + span * (1 - std::exp(-(d - start) / span));
  return hip + (goal - hip) * (std::max(d_free, soft) / d);
}

}  // namespace

FootLockSetup make_foot_lock(const Library& lib, const MeasureSetup& m, const FootLockParams& p) {
  FootLockSetup fl;
  const LibraryMotion& mo = lib.motion;
  if (!p.enabled || mo.frame_count() == 0) return fl;
  fl.legs = find_legs(m);
  if (fl.legs.empty()) return fl;
  const LocalFeet local = local_feet(mo, m, fl.legs);
  const std::vector<float> ankle_speed = point_speeds(lib, local.ankles, fl.legs.size());
  const std::vector<float> toe_speed = point_speeds(lib, local.toes, fl.legs.size());
  detect_contacts(fl, local, ankle_speed, toe_speed, mo.frame_count(), mo.fps, p);
  std::vector<size_t> on_ways(m.parents.size(), 0);  // how many legs' ways pass each joint
  for (const Leg& g : fl.legs)
    for (int j = g.toe >= 0 ? g.toe : g.ankle; j >= 0; j = m.parents[static_cast<size_t>(j)]) ++on_ways[static_cast<size_t>(j)];
  for (size_t j = 0; j < on_ways.size(); ++j)
    if (on_ways[j] == fl.legs.size()) fl.trunk.push_back(static_cast<int>(j));  // joints are stored parents first
  for (const Leg& g : fl.legs) {
    std::vector<int> way;
    for (int j = g.toe >= 0 ? g.toe : g.ankle; j >= 0; j = m.parents[static_cast<size_t>(j)])
      if (on_ways[static_cast<size_t>(j)] < fl.legs.size()) way.push_back(j);
    fl.leg_joints.emplace_back(way.rbegin(), way.rend());
    std::vector<int> below;  // the pelvis (excluded) down to the ankle
    for (int j = g.ankle; j > 0 && j != m.pelvis; j = m.parents[static_cast<size_t>(j)]) below.push_back(j);
    fl.pelvis_to_ankle.emplace_back(below.rbegin(), below.rend());
  }
  for (const V3& o : m.offsets) fl.offsets4.insert(fl.offsets4.end(), {o.x, o.y, o.z, 0.0f});
  fl.release_step = p.release > 0 ? static_cast<float>(1.0 / (p.release * mo.fps)) : 1.0f;
  fl.max_drift = static_cast<float>(p.max_drift);
  fl.start_step = p.start_speed > 0 ? static_cast<float>(p.start_speed / mo.fps) : 0.0f;
  fl.enabled = true;
  return fl;
}

namespace {

// World transforms down a chain of n joints (each the child of the one
// before, the first's parent placed already), the running transform kept in
// registers (rt::Lanes: the same bits as quatf.h's forms); the first
// `rotated` of them get their world rotation (a toe's is not needed).
inline void fk_chain(const FootLockSetup& fl, const MeasureSetup& m, const int* chain, size_t n, size_t rotated,
                     const float* rotations, V3* pos, Q4* world) {
  if (n == 0) return;
  const size_t p = static_cast<size_t>(m.parents[static_cast<size_t>(chain[0])]);
  rt::Lanes rot = rt::load_lanes(&world[p].w), at = rt::lanes(pos[p]);
  for (size_t i = 0; i < n; ++i) {
    const size_t u = static_cast<size_t>(chain[i]);
    at = rt::add(at, rt::rotate(rot, rt::load_lanes(&fl.offsets4[4 * u])));
    rt::store_v3(at, &pos[u]);
    if (i < rotated) {
      rot = rt::mul(rot, rt::load_lanes(rotations + 4 * u));
      world[u] = rt::to_q4(rot);
    }
  }
}

}  // namespace

void leg_positions(const FootLockSetup& fl, const MeasureSetup& m, const std::vector<LegLock>& st, int frame,
                   V3 root_pos, const float* rotations, V3* pos, Q4* world) {
  // The trunk is joint 0 and the chain below it to where the legs part.
  world[0] = rt::load_q(rotations);
  pos[0] = root_pos;
  fk_chain(fl, m, fl.trunk.data() + 1, fl.trunk.size() - 1, fl.trunk.size() - 1, rotations, pos, world);
  const std::uint8_t* plants = fl.plants(frame);
  for (size_t l = 0; l < fl.legs.size(); ++l) {
    if (!st[l].active(plants && plants[l])) continue;
    const std::vector<int>& way = fl.leg_joints[l];
    fk_chain(fl, m, way.data(), way.size(), fl.legs[l].toe < 0 ? way.size() : way.size() - 1, rotations, pos, world);
  }
}

bool feet_need_lock(const FootLockSetup& fl, const std::vector<LegLock>& st, int frame) {
  const std::uint8_t* plants = fl.plants(frame);
  for (size_t l = 0; l < fl.legs.size(); ++l)
    if (st[l].active(plants && plants[l])) return true;
  return false;
}

namespace {

// What one leg's IK reads (rows of four floats: vectors as (x, y, z, 0),
// rotations as (w, x, y, z)).
struct LegSolve {
  float hip[4], knee[4], ankle[4], goal[4], hinge[4];  // world positions, the goal, the knee's hinge (world)
  float parent[4], thigh[4], shin[4], foot[4], turn[4];  // world rotations of the hip's parent, hip, knee, ankle; the foot's turn
  float* out[3];  // where the hip's, knee's and ankle's new local rotations go
};

// The hinge IK's world pre-rotations (swing: the thigh's, bend: the knee's
// about its hinge): about the leg's own knee hinge (a near-straight leg's
// current plane is noise and would turn the knee sideways), in closed form;
// where no turn about the hinge reaches, first about it, then once more in
// the plane that gave.
void leg_ik(const LegSolve& s, rt::Lanes* swing, rt::Lanes* bend) {
#ifdef MP_QUATF_SSE
  if (rt::hinge_two_bone_ik_lanes(rt::load_lanes(s.hip), rt::load_lanes(s.knee), rt::load_lanes(s.ankle),
                                  rt::load_lanes(s.goal), rt::load_lanes(s.hinge), swing, bend))
    return;
#endif
  auto e = [](const float* v) { return Vec3f(v[0], v[1], v[2]); };
  const Vec3f h = e(s.hip), k = e(s.knee), a = e(s.ankle), t = e(s.goal), axis = e(s.hinge);
  Quatf du, dk;  // NOLINT(cppcoreguidelines-init-variables): set by the IK
  if (!hinge_two_bone_ik_t<float>(h, k, a, t, axis, &du, &dk)) {
    Quatf du1, dl1, du2, dl2;  // NOLINT(cppcoreguidelines-init-variables): set by the IK
    two_bone_ik_t<float>(h, k, a, t, axis, &du1, &dl1, true);
    const Vec3f knee1 = h + du1 * (k - h), ankle1 = knee1 + dl1 * (a - k);
    two_bone_ik_t<float>(h, knee1, ankle1, t, du1 * axis, &du2, &dl2);
    du = du2 * du1;
    dk = du.conjugate() * (dl2 * dl1);
  }
  *swing = rt::lanes(to_f(du));
  *bend = rt::lanes(to_f(dk));
}

// The leg's IK towards `goal` (drawn in already), set up in `s`.
void leg_solve(const Leg& g, const MeasureSetup& m, const V3* pos, const Q4* world, V3 goal, Q4 turn, float* rotations,
               LegSolve& s) {
  const size_t h = static_cast<size_t>(g.hip), k = static_cast<size_t>(g.knee), a = static_cast<size_t>(g.ankle);
  auto vec = [](V3 v, float* dst) { dst[0] = v.x, dst[1] = v.y, dst[2] = v.z, dst[3] = 0; };
  vec(pos[h], s.hip);
  vec(pos[k], s.knee);
  vec(pos[a], s.ankle);
  vec(goal, s.goal);
  rt::store_lanes(rt::rotate(rt::load_lanes(&world[h].w), rt::lanes(g.hinge)), s.hinge);
  const int parent = m.parents[h];
  rt::store_q(parent >= 0 ? world[static_cast<size_t>(parent)] : Q4{1, 0, 0, 0}, s.parent);
  rt::store_q(world[h], s.thigh);
  rt::store_q(world[k], s.shin);
  rt::store_q(world[a], s.foot);
  rt::store_q(turn, s.turn);
  s.out[0] = rotations + 4 * h;
  s.out[1] = rotations + 4 * k;
  s.out[2] = rotations + 4 * a;
}

// Solves one leg: hip and knee turned, the ankle's world rotation kept but
// for the turn about the vertical (the foot's held heading).
void solve_leg(const LegSolve& s) {
  using rt::Lanes;
  Lanes swing, bend;  // NOLINT(cppcoreguidelines-init-variables): set by the IK
  leg_ik(s, &swing, &bend);
  const Lanes rp = rt::load_lanes(s.parent), wh = rt::load_lanes(s.thigh), bent = rt::mul(bend, rt::load_lanes(s.shin));
  const Lanes shin = rt::mul(swing, bent);  // the shin's new world rotation
  const Lanes local[3] = {rt::normalized(rt::mul(rt::conj(rp), rt::mul(swing, wh))),
                          rt::normalized(rt::mul(rt::conj(wh), bent)),
                          rt::normalized(rt::mul(rt::conj(shin), rt::mul(rt::load_lanes(s.turn), rt::load_lanes(s.foot))))};
  for (int i = 0; i < 3; ++i) rt::store_near(local[i], s.out[i]);  // on the unlocked side
}

// A part of a yaw quaternion's turn (w of it, normalised lerp from no turn).
inline Q4 part_turn(float qw, float qz, float w) {
  const float pw = 1 - w + w * qw, pz = w * qz, n = 1 / std::sqrt(pw * pw + pz * pz);
  return {pw * n, 0, 0, pz * n};
}

// Releasing, the vertical part of the offset fades this many times faster
// than the rest: a held toe ends its heel off a centimetre or two below the
// free one, and fading both together kept the foot on the floor while it
// caught up (a drag: most of the locked crowd's sliding). x3 or an instant
// drop slide less still but raise the junction acceleration.
constexpr float kLiftFade = 2.0f;

// Where the lock puts the ankle, and the foot's turn, at weight (1 = held,
// falling to 0 on release): held, the ankle lock itself or the toe lock less
// the foot (turned to the held heading); releasing, the offset and turn at
// the release fading with the smoothstep of the weight (so the foot keeps
// the free foot's speed, not lag behind it), its height kLiftFade faster.
struct LegGoal {
  V3 ankle;
  Q4 turn;
};

inline LegGoal leg_goal(const LegLock& s, const FreeFoot& f, float weight) {
  if (!s.held) {
    const float w = smooth(weight), wz = smooth(std::max(0.0f, 1 - kLiftFade * (1 - weight)));
    return {f.ankle + V3{s.lock.x * w, s.lock.y * w, s.lock.z * wz}, part_turn(s.turn_w, s.turn_z, w)};
  }
  const Q4 full = f.heading ? heading_turn(f.fx, f.fy, s.dir_x, s.dir_y, 1) : Q4{1, 0, 0, 0};
  return {s.kind == FootLockSetup::kToe ? s.lock - rt::rotate(full, f.toe_offset) : s.lock, full};
}

// A new (or switched) lock of `kind` where the foot is shown, so nothing jumps.
void lock_where_shown(LegLock& s, const FreeFoot& f, std::uint8_t kind) {
  const LegGoal shown = s.weight > 0 ? leg_goal(s, f, s.weight) : LegGoal{f.ankle, Q4{1, 0, 0, 0}};
  s.lock = kind == FootLockSetup::kToe ? shown.ankle + rt::rotate(shown.turn, f.toe_offset) : shown.ankle;
  if (f.heading) {
    const V3 dir = rt::rotate(shown.turn, V3{f.fx, f.fy, 0});
    const float r = 1 / std::sqrt(dir.x * dir.x + dir.y * dir.y);
    s.dir_x = dir.x * r;
    s.dir_y = dir.y * r;
  }
  s.kind = kind;
}

// Lets go: the offset from the free ankle and the turn now fade out, over
// release x sqrt(distance / release_reach) for a foot far from its free
// place (the smoothstep's peak acceleration grows with the distance over
// the square of its time), else over release.
void release(const FootLockSetup& fl, const Leg& g, LegLock& s, const FreeFoot& f, const LegGoal& held, bool planted) {
  s.lock = held.ankle - f.ankle;
  s.turn_w = held.turn.w;
  s.turn_z = held.turn.z;
  s.held = 0;
  s.wait = planted ? 1 : 0;
  const float far = rt::length(s.lock) / (fl.release_reach * g.length);
  s.release_step = fl.release_step < 1 && far > 1 ? fl.release_step / std::sqrt(far) : fl.release_step;
}

// A toe held beyond the leg's soft reach (the body went on in the heel-off): let go rather than drag.
inline bool out_of_reach(const Leg& g, const LegLock& s, const FreeFoot& f, V3 hip, V3 ankle_goal) {
  if (s.kind != FootLockSetup::kToe) return false;
  const float d = rt::length(ankle_goal - hip);
  return d > kSoftReach * g.length && d > rt::length(f.ankle - hip);
}

// The ankle of the previous frame's unlocked pose (PrevPose), by FK from the pelvis down.
V3 prev_ankle(const MeasureSetup& m, const std::vector<int>& way, const PrevPose& prev) {
  rt::Lanes rot = rt::load_lanes(prev.rotations);
  V3 p = prev.pelvis;
  for (size_t i = 0; i < way.size(); ++i) {
    const size_t j = static_cast<size_t>(way[i]);
    p = p + rt::to_v3(rt::rotate(rot, rt::lanes(m.offsets[j])));
    if (i + 1 < way.size()) rot = rt::mul(rot, rt::load_lanes(prev.rotations + 4 * j));
  }
  return p;
}

// True when the shown ankle moved faster than a lock may start on (the
// contact waits until it slows; with no previous frame it starts at once).
inline bool too_fast_to_lock(const FootLockSetup& fl, const MeasureSetup& m, size_t leg, const FreeFoot& f,
                             const PrevPose& prev) {
  if (!prev.rotations || fl.start_step <= 0) return false;
  return rt::length(f.ankle - prev_ankle(m, fl.pelvis_to_ankle[leg], prev)) > fl.start_step * fl.legs[leg].length;
}

// One leg through one output frame whose FK is done (f: the free foot,
// hip: the hip's position; plant: the played frame's contact; the leg
// active): the lock's state moved on. True where the IK moves the leg, to
// `goal` (the ankle drawn in softly, the foot's turn).
bool next_goal(const FootLockSetup& fl, const MeasureSetup& m, size_t l, LegLock& s, std::uint8_t plant,
               const FreeFoot& f, V3 hip, const PrevPose& prev, LegGoal& goal) {
  const Leg& g = fl.legs[l];
  bool have_goal = false;  // the held goal, computed once
  if (s.held) {
    goal = leg_goal(s, f, 1);
    have_goal = true;
    const V3 free_point = s.kind == FootLockSetup::kToe ? f.ankle + f.toe_offset : f.ankle;
    if (!plant || rt::length(s.lock - free_point) > fl.max_drift * g.length || out_of_reach(g, s, f, hip, goal.ankle)) {
      release(fl, g, s, f, goal, plant != 0);
      have_goal = false;
    } else if (plant != s.kind) {
      lock_where_shown(s, f, plant);  // heel off (ankle -> toe) or heel down (toe -> ankle): the other point held
      have_goal = false;
    }
  } else if (plant == FootLockSetup::kAnkle && !s.wait && !too_fast_to_lock(fl, m, l, f, prev)) {
    // Locks start with the heel down (a toe is held only on from there: a
    // toe low at the end of a swing is still landing), where the foot is
    // shown, a fading release included.
    lock_where_shown(s, f, plant);
    s.held = 1;
    s.weight = 1;
  }
  if (!s.held) s.weight = std::max(0.0f, s.weight - s.release_step);
  if (s.weight <= 0) return false;
  if (!have_goal) goal = leg_goal(s, f, s.weight);
  if (rt::dot(goal.ankle - f.ankle, goal.ankle - f.ankle) < 1e-8f && std::abs(goal.turn.z) < 5e-5f) return false;
  goal.ankle = soft_goal(g, hip, f.ankle, goal.ankle);
  return true;
}

// The legs that the lock may touch in some of n consecutive frames from the
// state `st` before the first (planted in one of them, or held or fading
// now: a leg none of that becomes active only by a contact): `needed` gets
// legs.size() flags. Returns whether any leg is needed.
bool legs_needed(const FootLockSetup& fl, const std::vector<LegLock>& st, const int* frames, int n,
                 std::uint8_t* needed) {
  bool any = false;
  for (size_t l = 0; l < fl.legs.size(); ++l) {
    bool need = st[l].active(false);
    for (int i = 0; i < n && !need; ++i) need = fl.plant(frames[i], l) != 0;
    needed[l] = need;
    any = any || need;
  }
  return any;
}

}  // namespace

int lock_feet(const FootLockSetup& fl, const MeasureSetup& m, std::vector<LegLock>& st, int frame, const V3* pos,
              const Q4* world, float* rotations, const PrevPose& prev) {
  int changed = 0;
  const std::uint8_t* plants = fl.plants(frame);
  for (size_t l = 0; l < fl.legs.size(); ++l) {
    const Leg& g = fl.legs[l];
    LegLock& s = st[l];
    const std::uint8_t plant = plants ? plants[l] : 0;
    if (!plant) s.wait = 0;
    if (!s.active(plant != 0)) continue;  // nothing held, nothing fading
    LegGoal goal;
    if (!next_goal(fl, m, l, s, plant, free_foot(g, pos), pos[static_cast<size_t>(g.hip)], prev, goal)) continue;
    LegSolve solve;
    leg_solve(g, m, pos, world, goal.ankle, goal.turn, rotations, solve);
    solve_leg(solve);
    ++changed;
  }
  return changed;
}

LockScratch::LockScratch(int joints, size_t legs_) : legs(legs_), needed(legs_) {
#ifdef MP_QUATF_SSE
  (void)joints;
#else
  pos.resize(static_cast<size_t>(joints));
  world.resize(static_cast<size_t>(joints));
#endif
}

#ifdef MP_QUATF_SSE

namespace {

using rt::Quats4;
using rt::Vecs4;

inline void put(const Vecs4& v, float (*rows)[4]) {
  _mm_store_ps(rows[0], v.x);
  _mm_store_ps(rows[1], v.y);
  _mm_store_ps(rows[2], v.z);
}
inline void put(const Quats4& q, float (*rows)[4]) {
  _mm_store_ps(rows[0], q.w);
  _mm_store_ps(rows[1], q.x);
  _mm_store_ps(rows[2], q.y);
  _mm_store_ps(rows[3], q.z);
}
inline Vecs4 vecs(const float (*rows)[4]) { return {_mm_load_ps(rows[0]), _mm_load_ps(rows[1]), _mm_load_ps(rows[2])}; }
inline Quats4 quats(const float (*rows)[4]) {
  return {_mm_load_ps(rows[0]), _mm_load_ps(rows[1]), _mm_load_ps(rows[2]), _mm_load_ps(rows[3])};
}
inline V3 lane(const float (*rows)[4], int i) { return {rows[0][i], rows[1][i], rows[2][i]}; }
inline void set_lane(float (*rows)[4], int i, V3 v) {
  rows[0][i] = v.x;
  rows[1][i] = v.y;
  rows[2][i] = v.z;
}

// leg_positions of four frames (fk_chain's arithmetic, a frame per lane) for
// the legs with `needed` set, what the lock reads of each kept in its
// LegLanes; the legs part where the trunk ends, so each goes on from the
// trunk's last transform.
void leg_lanes(const FootLockSetup& fl, const float* const* rotations, const V3* root, const std::uint8_t* needed,
               LegLanes* lanes) {
  auto local = [&](size_t j) {
    return rt::load_quats4(rotations[0] + 4 * j, rotations[1] + 4 * j, rotations[2] + 4 * j, rotations[3] + 4 * j);
  };
  // Leg l's joint u at `at`, its parent's world rotation `parent`, its own `world` (not for a toe).
  auto keep = [&](size_t l, int u, const Quats4& parent, const Quats4& world, const Vecs4& at) {
    const Leg& g = fl.legs[l];
    LegLanes& o = lanes[l];
    if (u == g.hip) {
      put(parent, o.parent);
      put(world, o.thigh);
      put(at, o.hip);
    } else if (u == g.knee) {
      put(world, o.shin);
      put(at, o.knee);
    } else if (u == g.ankle) {
      put(world, o.foot);
      put(at, o.ankle);
    } else if (u == g.toe) {
      put(at, o.toe);
    }
  };
  // Joints first.. of a chain, the first `rotated` of them turned; `kept` (leg l) keeps what it reads of each.
  auto chain = [&](const std::vector<int>& joints, size_t first, size_t rotated, Quats4& rot, Vecs4& at, auto kept) {
    for (size_t i = first; i < joints.size(); ++i) {
      const size_t u = static_cast<size_t>(joints[i]);
      const float* o = &fl.offsets4[4 * u];
      at = rt::add(at, rt::rotate(rot, Vecs4{_mm_set1_ps(o[0]), _mm_set1_ps(o[1]), _mm_set1_ps(o[2])}));
      const Quats4 parent = rot;
      if (i < rotated) rot = rt::mul(rot, local(u));
      kept(joints[i], parent, rot, at);
    }
  };
  Quats4 rot = local(0);
  Vecs4 at{_mm_setr_ps(root[0].x, root[1].x, root[2].x, root[3].x), _mm_setr_ps(root[0].y, root[1].y, root[2].y, root[3].y),
           _mm_setr_ps(root[0].z, root[1].z, root[2].z, root[3].z)};
  // The trunk's joints are every leg's (one leg: the whole of it).
  chain(fl.trunk, 1, fl.trunk.size(), rot, at, [&](int u, const Quats4& parent, const Quats4& world, const Vecs4& p) {
    for (size_t l = 0; l < fl.legs.size(); ++l)
      if (needed[l]) keep(l, u, parent, world, p);
  });
  for (size_t l = 0; l < fl.legs.size(); ++l) {
    if (!needed[l]) continue;
    Quats4 leg_rot = rot;
    Vecs4 leg_at = at;
    const std::vector<int>& way = fl.leg_joints[l];
    chain(way, 0, fl.legs[l].toe < 0 ? way.size() : way.size() - 1, leg_rot, leg_at,
          [&](int u, const Quats4& parent, const Quats4& world, const Vecs4& p) { keep(l, u, parent, world, p); });
  }
}

inline Quats4 select(__m128 mask, const Quats4& yes, const Quats4& no) {
  auto pick = [mask](__m128 a, __m128 b) { return _mm_or_ps(_mm_and_ps(mask, a), _mm_andnot_ps(mask, b)); };
  return {pick(yes.w, no.w), pick(yes.x, no.x), pick(yes.y, no.y), pick(yes.z, no.z)};
}

// Leg l's IK and output rotations in the frames of o.solve, the four frames
// at once (solve_leg's arithmetic per lane: the same bits; the other lanes'
// rows are written back unchanged). A lane the four-lane IK leaves (refused,
// or a swing nearly opposite) takes the one-leg IK's swing and bend.
void solve_lanes(const FootLockSetup& fl, size_t l, const LegLanes& o, float* const* rows) {
  const Leg& g = fl.legs[l];
  const Vecs4 hip = vecs(o.hip), knee = vecs(o.knee), ankle = vecs(o.ankle), goal = vecs(o.goal);
  const Quats4 thigh = quats(o.thigh);
  const Vecs4 hinge = rt::rotate(thigh, Vecs4{_mm_set1_ps(g.hinge.x), _mm_set1_ps(g.hinge.y), _mm_set1_ps(g.hinge.z)});
  Quats4 swing, bend;  // NOLINT(cppcoreguidelines-init-variables): set by the IK
  const int solved = rt::hinge_two_bone_ik_quads(hip, knee, ankle, goal, hinge, &swing, &bend);
  if (o.solve & ~solved) {
    alignas(16) float sw[4][4], be[4][4], axis[3][4];
    rt::store_quats4(swing, sw[0], sw[1], sw[2], sw[3]);
    rt::store_quats4(bend, be[0], be[1], be[2], be[3]);
    put(hinge, axis);
    for (int i = 0; i < 4; ++i)
      if (o.solve & ~solved & (1 << i)) {
        LegSolve s;
        auto row = [i](const float (*src)[4], float* dst) { dst[0] = src[0][i], dst[1] = src[1][i], dst[2] = src[2][i], dst[3] = 0; };
        row(o.hip, s.hip);
        row(o.knee, s.knee);
        row(o.ankle, s.ankle);
        row(o.goal, s.goal);
        row(axis, s.hinge);
        rt::Lanes a, b;  // NOLINT(cppcoreguidelines-init-variables): set by the IK
        leg_ik(s, &a, &b);
        rt::store_lanes(a, sw[i]);
        rt::store_lanes(b, be[i]);
      }
    swing = rt::load_quats4(sw[0], sw[1], sw[2], sw[3]);
    bend = rt::load_quats4(be[0], be[1], be[2], be[3]);
  }
  const __m128 zero = _mm_setzero_ps();
  const Quats4 rp = quats(o.parent), turn{_mm_load_ps(o.turn_w), zero, zero, _mm_load_ps(o.turn_z)};
  const Quats4 bent = rt::mul(bend, quats(o.shin)), shin = rt::mul(swing, bent);
  const Quats4 local[3] = {rt::normalized(rt::mul(rt::conj(rp), rt::mul(swing, thigh))),
                           rt::normalized(rt::mul(rt::conj(thigh), bent)),
                           rt::normalized(rt::mul(rt::conj(shin), rt::mul(turn, quats(o.foot))))};
  const __m128i bits = _mm_setr_epi32(1, 2, 4, 8);
  const __m128 moved = _mm_castsi128_ps(_mm_cmpeq_epi32(_mm_and_si128(_mm_set1_epi32(o.solve), bits), bits));
  const int joints[3] = {g.hip, g.knee, g.ankle};
  for (int i = 0; i < 3; ++i) {
    const size_t j = 4 * static_cast<size_t>(joints[i]);
    float* const p[4] = {rows[0] + j, rows[1] + j, rows[2] + j, rows[3] + j};
    const Quats4 old = rt::load_quats4(p[0], p[1], p[2], p[3]);
    const Quats4 now = rt::in_hemisphere(local[i], old);  // on the unlocked side
    rt::store_quats4(o.solve == 0xF ? now : select(moved, now, old), p[0], p[1], p[2], p[3]);
  }
}

}  // namespace

int lock_feet4(const FootLockSetup& fl, const MeasureSetup& m, std::vector<LegLock>& st, const int* frames, int n,
               float* const* rows, const V3* roots, const PrevPose* prev, LockScratch& scratch) {
  // The legs' state changes only where some leg needs the lock; the FK only of legs that may.
  if (!legs_needed(fl, st, frames, n, scratch.needed.data())) return 0;
  float* rows4[4];
  V3 roots4[4];
  for (int i = 0; i < 4; ++i) {  // short: the last frame again
    rows4[i] = rows[std::min(i, n - 1)];
    roots4[i] = roots[std::min(i, n - 1)];
  }
  const float* const* lanes_of = rows4;
  leg_lanes(fl, lanes_of, roots4, scratch.needed.data(), scratch.legs.data());
  const size_t L = fl.legs.size();
  for (LegLanes& o : scratch.legs) o.solve = 0;
  for (int i = 0; i < n; ++i) {
    const std::uint8_t* plants = fl.plants(frames[i]);
    bool any = false;  // feet_need_lock
    for (size_t l = 0; l < L && !any; ++l) any = st[l].active(plants && plants[l]);
    if (!any) continue;
    for (size_t l = 0; l < L; ++l) {
      const Leg& g = fl.legs[l];
      LegLock& s = st[l];
      const std::uint8_t plant = plants ? plants[l] : 0;
      if (!plant) s.wait = 0;
      if (!s.active(plant != 0)) continue;  // nothing held, nothing fading
      LegLanes& o = scratch.legs[l];
      const V3 ankle = lane(o.ankle, i);
      LegGoal goal;
      if (!next_goal(fl, m, l, s, plant, free_foot(ankle, g.toe >= 0, g.toe >= 0 ? lane(o.toe, i) : ankle),
                     lane(o.hip, i), prev[i], goal))
        continue;
      set_lane(o.goal, i, goal.ankle);
      o.turn_w[i] = goal.turn.w;
      o.turn_z[i] = goal.turn.z;
      o.solve |= 1 << i;
    }
  }
  int changed = 0;
  for (size_t l = 0; l < L; ++l) {
    LegLanes& o = scratch.legs[l];
    if (!o.solve) continue;
    for (int i = 0; i < 4; ++i) changed += o.solve >> i & 1;
    for (int i = n; i < 4; ++i) {  // the repeated frame is written the same way again
      set_lane(o.goal, i, lane(o.goal, n - 1));
      o.turn_w[i] = o.turn_w[n - 1];
      o.turn_z[i] = o.turn_z[n - 1];
      if (o.solve >> (n - 1) & 1) o.solve |= 1 << i;
    }
    solve_lanes(fl, l, o, rows4);
  }
  return changed;
}

#else

int lock_feet4(const FootLockSetup& fl, const MeasureSetup& m, std::vector<LegLock>& st, const int* frames, int n,
               float* const* rows, const V3* roots, const PrevPose* prev, LockScratch& scratch) {
  if (!legs_needed(fl, st, frames, n, scratch.needed.data())) return 0;
  int changed = 0;
  for (int i = 0; i < n; ++i) {
    if (!feet_need_lock(fl, st, frames[i])) continue;
    leg_positions(fl, m, st, frames[i], roots[i], rows[i], scratch.pos.data(), scratch.world.data());
    changed += lock_feet(fl, m, st, frames[i], scratch.pos.data(), scratch.world.data(), rows[i], prev[i]);
  }
  return changed;
}

#endif

}  // namespace mp
