#include "runtime/foot_lock.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "motion/two_bone_ik.h"

namespace mp {

using rt::Q4;
using rt::V3;

namespace {

using Vec3f = Eigen::Vector3f;
using Quatf = Eigen::Quaternionf;
inline Vec3f to_e(V3 v) { return {v.x, v.y, v.z}; }
inline Quatf to_e(Q4 q) { return Quatf(q.w, q.x, q.y, q.z); }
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

// Ankle positions in the pelvis ground frame (frames x legs), and each
// leg's knee axis in its hip frame averaged over clearly bent frames.
std::vector<V3> local_ankles(const LibraryMotion& mo, const MeasureSetup& m, std::vector<Leg>& legs) {
  const int J = mo.skeleton.size(), F = mo.frame_count();
  const size_t L = legs.size();
  std::vector<V3> out(static_cast<size_t>(F) * L), pos(static_cast<size_t>(J));
  std::vector<Q4> world(static_cast<size_t>(J));
  std::vector<V3> hinge(L);
  for (int f = 0; f < F; ++f) {
    world_positions(m, rt::load_v(&mo.root_offsets[static_cast<size_t>(f) * 3]),
                    &mo.rotations[static_cast<size_t>(f) * static_cast<size_t>(J) * 4], pos.data(), world.data());
    for (size_t l = 0; l < L; ++l) {
      const Leg& g = legs[l];
      out[static_cast<size_t>(f) * L + l] = pos[static_cast<size_t>(g.ankle)];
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

// Horizontal world speed of each ankle per library frame [m/s], from the
// first place a connection plays the frame and its successor (else its
// predecessor); frames never played in order: infinite (never a contact).
std::vector<float> ankle_speeds(const Library& lib, const std::vector<V3>& local, size_t L) {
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

// Contact = low (above the leg's standing height by at most the tolerance)
// and slow; runs shorter than min_duration over consecutive frames dropped.
void detect_contacts(FootLockSetup& fl, const std::vector<V3>& local, const std::vector<float>& speed, int F,
                     double fps, const FootLockParams& p) {
  const size_t L = fl.legs.size();
  fl.contact.assign(static_cast<size_t>(F) * L, 0);
  const int min_frames = std::max(1, static_cast<int>(std::ceil(p.min_duration * fps - 1e-9)));
  for (size_t l = 0; l < L; ++l) {
    std::vector<float> z(static_cast<size_t>(F));
    for (int f = 0; f < F; ++f) z[static_cast<size_t>(f)] = local[static_cast<size_t>(f) * L + l].z;
    const float standing = percentile(z, 0.10);
    const float leg = fl.legs[l].length;
    auto flag = [&](int f) -> std::uint8_t& { return fl.contact[static_cast<size_t>(f) * L + l]; };
    for (int f = 0; f < F; ++f)
      flag(f) = z[static_cast<size_t>(f)] <= standing + static_cast<float>(p.height_tolerance) * leg &&
                speed[static_cast<size_t>(f) * L + l] < static_cast<float>(p.speed_threshold) * leg;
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
}

inline float smooth(float w) { return w * w * (3 - 2 * w); }

inline float wrap(float a) { return std::remainder(a, 6.28318530718f); }

// Heading of the ankle -> toe direction; false when the foot points (nearly) straight down or up.
inline bool toe_heading(const Leg& g, const V3* pos, float& yaw) {
  if (g.toe < 0) return false;
  const V3 d = pos[static_cast<size_t>(g.toe)] - pos[static_cast<size_t>(g.ankle)];
  if (d.x * d.x + d.y * d.y < 1e-6f * rt::dot(d, d)) return false;
  yaw = std::atan2(d.y, d.x);
  return true;
}

// A goal beyond kSoftReach of the leg's length (and beyond where the
// unlocked pose has the ankle) is drawn in softly, so the leg never locks
// straight: near full extension the knee moves fast for a small change of
// reach, and would pop when the lock lets go.
constexpr float kSoftReach = 0.985f;

V3 soft_goal(const Leg& g, V3 hip, V3 free, V3 goal) {
  const float d = rt::length(goal - hip), d_free = rt::length(free - hip), start = kSoftReach * g.length;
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
  const std::vector<V3> local = local_ankles(mo, m, fl.legs);
  const std::vector<float> speed = ankle_speeds(lib, local, fl.legs.size());
  detect_contacts(fl, local, speed, mo.frame_count(), mo.fps, p);
  std::vector<std::uint8_t> on_path(m.parents.size(), 0);
  for (const Leg& g : fl.legs)
    for (int j = g.toe >= 0 ? g.toe : g.ankle; j >= 0; j = m.parents[static_cast<size_t>(j)]) on_path[static_cast<size_t>(j)] = 1;
  for (size_t j = 0; j < on_path.size(); ++j)
    if (on_path[j]) fl.fk_joints.push_back(static_cast<int>(j));  // joints are stored parents first
  fl.release_step = p.release > 0 ? static_cast<float>(1.0 / (p.release * mo.fps)) : 1.0f;
  fl.max_drift = static_cast<float>(p.max_drift);
  fl.enabled = true;
  return fl;
}

void leg_positions(const FootLockSetup& fl, const MeasureSetup& m, V3 root_pos, const float* rotations, V3* pos,
                   Q4* world) {
  for (int j : fl.fk_joints) {
    const size_t u = static_cast<size_t>(j);
    if (j == 0) {
      world[0] = rt::load_q(rotations);
      pos[0] = root_pos;
      continue;
    }
    const size_t p = static_cast<size_t>(m.parents[u]);
    world[u] = rt::mul(world[p], rt::load_q(rotations + 4 * u));
    pos[u] = pos[p] + rt::rotate(world[p], m.offsets[u]);
  }
}

bool feet_need_lock(const FootLockSetup& fl, const std::vector<LegLock>& st, int frame) {
  for (size_t l = 0; l < fl.legs.size(); ++l)
    if (st[l].weight > 0 || fl.planted(frame, l)) return true;
  return false;
}

namespace {

// The leg's IK towards `goal`: hip and knee turned, the ankle's world
// rotation kept but for a turn `turn` about the vertical (the foot's held heading).
void solve_leg(const Leg& g, const MeasureSetup& m, const V3* pos, const Q4* world, V3 goal, float turn,
               float* rotations) {
  const size_t h = static_cast<size_t>(g.hip), k = static_cast<size_t>(g.knee), a = static_cast<size_t>(g.ankle);
  // First about the leg's own knee axis (a near-straight leg's plane is
  // noise), then once more in the plane that gave, which lands exactly.
  const Vec3f hip = to_e(pos[h]), knee = to_e(pos[k]), ankle = to_e(pos[a]);
  const Vec3f target = to_e(soft_goal(g, pos[h], pos[a], goal));
  const Vec3f hinge = to_e(rt::rotate(world[h], g.hinge));
  Quatf du1, dl1, du2, dl2;  // NOLINT(cppcoreguidelines-init-variables): set by the IK
  two_bone_ik_t<float>(hip, knee, ankle, target, hinge, &du1, &dl1, true);
  const Vec3f knee1 = hip + du1 * (knee - hip), ankle1 = knee1 + dl1 * (ankle - knee);
  Quatf du = du1, dl = dl1;
  if ((ankle1 - target).squaredNorm() > 1e-8f) {  // more than 0.1 mm off: the knee plane was not the hinge's
    two_bone_ik_t<float>(hip, knee1, ankle1, target, du1 * hinge, &du2, &dl2);
    du = du2 * du1;
    dl = dl2 * dl1;
  }
  const Quatf rh = (du * to_e(world[h])).normalized(), rk = (dl * to_e(world[k])).normalized();
  const int parent = m.parents[h];
  const Quatf rp = parent >= 0 ? to_e(world[static_cast<size_t>(parent)]) : Quatf::Identity();
  const Quatf local[3] = {(rp.conjugate() * rh).normalized(), (rh.conjugate() * rk).normalized(),
                          (rk.conjugate() * to_e(rt::mul(rt::yaw_q(turn), world[a]))).normalized()};
  const size_t joints[3] = {h, k, a};
  for (int i = 0; i < 3; ++i) {
    float* q = rotations + 4 * joints[i];
    Q4 r = to_f(local[i]);
    if (r.w * q[0] + r.x * q[1] + r.y * q[2] + r.z * q[3] < 0) r = {-r.w, -r.x, -r.y, -r.z};  // the unlocked side
    rt::store_q(r, q);
  }
}

}  // namespace

int lock_feet(const FootLockSetup& fl, const MeasureSetup& m, std::vector<LegLock>& st, int frame, const V3* pos,
              const Q4* world, float* rotations) {
  int changed = 0;
  for (size_t l = 0; l < fl.legs.size(); ++l) {
    const Leg& g = fl.legs[l];
    LegLock& s = st[l];
    const V3 free = pos[static_cast<size_t>(g.ankle)];
    float heading = 0;
    const bool has_heading = toe_heading(g, pos, heading);
    const bool planted = fl.planted(frame, l);
    if (!planted) s.wait = 0;
    if (s.held && (!planted || rt::length(s.lock - free) > fl.max_drift * g.length)) {
      s.held = 0;  // release: the weight fades from here
      s.wait = planted;
    } else if (!s.held && planted && !s.wait) {
      // Lock where the ankle is shown now (a fading release included), so nothing jumps.
      s.lock = s.weight > 0 ? free + (s.lock - free) * smooth(s.weight) : free;
      s.yaw = s.weight > 0 ? heading + wrap(s.yaw - heading) * smooth(s.weight) : heading;
      s.held = 1;
      s.weight = 1;
    }
    if (!s.held) s.weight = std::max(0.0f, s.weight - fl.release_step);
    if (s.weight <= 0) continue;
    const float w = smooth(s.weight);
    const V3 goal = free + (s.lock - free) * w;
    const float turn = has_heading ? wrap(s.yaw - heading) * w : 0.0f;
    if (rt::dot(goal - free, goal - free) < 1e-8f && std::abs(turn) < 1e-4f) continue;  // held where it is shown
    solve_leg(g, m, pos, world, goal, turn, rotations);
    ++changed;
  }
  return changed;
}

}  // namespace mp
