#include "retarget/retarget.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "common/error.h"
#include "common/parallel.h"

namespace mp {

namespace {

using Mat3 = Eigen::Matrix3d;

bool is_ancestor(const Skeleton& s, int a, int j) {
  for (int k = j; k >= 0; k = s.joints[k].parent) {
    if (k == a) return true;
  }
  return false;
}

// Orthonormal frame with columns (primary, secondary, primary x secondary);
// `ref` is made orthogonal to `primary`, `alt` is used when they are nearly parallel.
Quat bone_frame(const Vec3& primary, const Vec3& ref, const Vec3& alt) {
  const Vec3 p = primary.normalized();
  Vec3 s = ref - p * p.dot(ref);
  if (s.norm() < 0.2 * ref.norm()) s = alt - p * p.dot(alt);
  s.normalize();
  Mat3 m;
  m.col(0) = p;
  m.col(1) = s;
  m.col(2) = p.cross(s);
  return Quat(m).normalized();
}

// Rest geometry and bone frames of the humanoid roles of one skeleton.
struct RoleFrames {
  std::vector<Vec3> pos;
  Vec3 up, left, forward;
  double eps = 1e-9;
  std::vector<int> axial;        // pelvis, spine..., chest, neck..., head
  std::vector<double> arc;       // cumulative rest length along `axial`
  std::vector<Quat> axial_frame; // bone frame of each axial joint (pelvis: bone towards the spine)
  Quat pelvis_frame, head_frame;
  std::array<std::array<Quat, kLimbRoleCount>, 2> limb_frame;
  std::array<std::array<Vec3, kLimbRoleCount>, 2> limb_dir;
};

Vec3 tip_direction(const Skeleton& s, const std::vector<Vec3>& P, int j, double eps, bool* ok) {
  const Joint& joint = s.joints[j];
  if (joint.has_end_site && joint.end_site.norm() > eps) {
    *ok = true;
    return joint.end_site.normalized();
  }
  Vec3 sum = Vec3::Zero();
  int n = 0;
  for (int k = j + 1; k < s.size(); ++k) {
    if (is_ancestor(s, j, k)) {
      sum += P[k];
      ++n;
    }
  }
  if (n > 0 && (sum / n - P[j]).norm() > eps) {
    *ok = true;
    return (sum / n - P[j]).normalized();
  }
  *ok = false;
  return Vec3::UnitY();
}

RoleFrames make_frames(const Skeleton& s, const HumanoidMap& m) {
  RoleFrames r;
  r.pos = rest_positions(s);
  const auto& P = r.pos;
  r.eps = 1e-6 * std::max(1e-9, leg_length(s, m));
  const auto& L = m.limb[Left];
  const auto& R = m.limb[Right];
  r.up = (P[m.head] - P[m.pelvis]).normalized();
  Vec3 left = P[L[Thigh]] - P[R[Thigh]];
  if (L[UpperArm] >= 0 && R[UpperArm] >= 0) left += P[L[UpperArm]] - P[R[UpperArm]];
  left -= r.up * r.up.dot(left);
  require(left.norm() > r.eps, "skeleton '" + s.joints[0].name + "': left and right legs coincide in the rest pose");
  r.left = left.normalized();
  r.forward = r.left.cross(r.up);

  r.axial.push_back(m.pelvis);
  r.axial.insert(r.axial.end(), m.spine.begin(), m.spine.end());
  if (m.chest >= 0) r.axial.push_back(m.chest);
  r.axial.insert(r.axial.end(), m.neck.begin(), m.neck.end());
  r.axial.push_back(m.head);
  r.arc.assign(r.axial.size(), 0.0);
  for (size_t i = 1; i < r.axial.size(); ++i) r.arc[i] = r.arc[i - 1] + (P[r.axial[i]] - P[r.axial[i - 1]]).norm();
  for (size_t i = 0; i < r.axial.size(); ++i) {
    Vec3 dir = r.up;
    for (size_t k = i + 1; k < r.axial.size(); ++k) {
      const Vec3 d = P[r.axial[k]] - P[r.axial[i]];
      if (d.norm() > r.eps) {
        dir = d.normalized();
        break;
      }
    }
    r.axial_frame.push_back(bone_frame(dir, r.forward, r.up));
  }
  r.pelvis_frame = bone_frame(r.up, r.forward, r.left);
  r.head_frame = r.pelvis_frame;

  for (int side : {Left, Right}) {
    const auto& S = m.limb[side];
    auto next_dir = [&](int role, std::initializer_list<int> next_roles, Vec3 fallback) {
      const int j = S[role];
      for (int n : next_roles) {
        if (S[n] >= 0 && (P[S[n]] - P[j]).norm() > r.eps) return Vec3((P[S[n]] - P[j]).normalized());
      }
      bool ok = false;
      Vec3 t = tip_direction(s, P, j, r.eps, &ok);
      return ok ? t : fallback;
    };
    auto& D = r.limb_dir[side];
    const Vec3 out = side == Left ? r.left : Vec3(-r.left);
    if (S[Clavicle] >= 0) D[Clavicle] = next_dir(Clavicle, {UpperArm, Forearm}, out);
    if (S[UpperArm] >= 0) D[UpperArm] = next_dir(UpperArm, {Forearm, Hand}, out);
    if (S[Forearm] >= 0) D[Forearm] = next_dir(Forearm, {Hand}, S[UpperArm] >= 0 ? D[UpperArm] : out);
    if (S[Hand] >= 0) D[Hand] = next_dir(Hand, {}, S[Forearm] >= 0 ? D[Forearm] : out);
    D[Thigh] = next_dir(Thigh, {Shin, Foot}, -r.up);
    D[Shin] = next_dir(Shin, {Foot}, D[Thigh]);
    D[Foot] = next_dir(Foot, {Toe}, r.forward);
    if (S[Toe] >= 0) D[Toe] = next_dir(Toe, {}, D[Foot]);
    for (int role = 0; role < kLimbRoleCount; ++role) {
      if (S[role] < 0) continue;
      const bool foot = role == Foot || role == Toe;
      r.limb_frame[side][role] = foot ? bone_frame(D[role], r.left, r.up) : bone_frame(D[role], r.forward, r.up);
    }
  }
  return r;
}

// Knee/elbow flexion axis from the motion: replaces the rest-forward
// secondary axis of the two bones when the motion bends the joint clearly.
void apply_hinge_twist(const Database& db, const HumanoidMap& m, RoleFrames& r, std::vector<std::string>& notes) {
  const int frames = db.frame_count();
  if (frames <= 0) return;
  const int J = db.joint_count();
  const int step = std::max(1, frames / 1500);
  struct Pair { int upper, lower; double k; const char* what; };
  const Pair pairs[] = {{Thigh, Shin, -1.0, "knee"}, {UpperArm, Forearm, 1.0, "elbow"}};
  std::vector<double> rot(static_cast<size_t>(J) * 4);
  for (int side : {Left, Right}) {
    for (const Pair& pr : pairs) {
      const int ju = m.limb[side][pr.upper], jl = m.limb[side][pr.lower];
      if (ju < 0 || jl < 0) continue;
      const Vec3 pu = r.limb_dir[side][pr.upper], pl = r.limb_dir[side][pr.lower];
      Vec3 hu = Vec3::Zero(), hl = Vec3::Zero();
      double weight = 0.0;
      int n = 0;
      for (int f = 0; f < frames; f += step) {
        forward_kinematics(db, f, false, nullptr, rot.data());
        const Quat ru = load_quat(&rot[static_cast<size_t>(ju) * 4]), rl = load_quat(&rot[static_cast<size_t>(jl) * 4]);
        const Vec3 c = (ru * pu).cross(rl * pl);
        hu += ru.conjugate() * c;
        hl += rl.conjugate() * c;
        weight += c.norm();
        ++n;
      }
      const std::string name = std::string(side_name(side)) + " " + pr.what;
      if (n == 0 || weight / n < 0.1 || hu.norm() < 0.7 * weight || hl.norm() < 0.7 * weight) {
        notes.push_back(name + " twist: the motion bends it too little or inconsistently; rest forward axis used");
        continue;
      }
      const Vec3 fu = (hu / pr.k).cross(pu), fl = (hl / pr.k).cross(pl);
      if (fu.norm() < 1e-9 || fl.norm() < 1e-9) continue;
      r.limb_frame[side][pr.upper] = bone_frame(pu, fu, r.up);
      r.limb_frame[side][pr.lower] = bone_frame(pl, fl, r.up);
    }
  }
}

// Twist of the bones the hinge rule does not cover (pelvis, spine chain,
// head, clavicles, hands, feet, toes), measured in the motion: the rest
// frame's secondary axis (body forward; left for feet) is replaced by the
// mean, over the motion, of the body's actual forward (left) direction seen
// in the joint's own frame. Skeletons whose captured motion holds a joint
// twisted against its rest pose (Bandai Namco's spine and shoulders by about
// 90 degrees, its feet by about 160) then retarget with the twist their own
// motion has, so retargeted frames compare with native ones in rotation
// (similarity, pose tests at the joins of prop patches), not only in
// direction. Applied to both sides or neither (retarget() decides).
void apply_motion_twist(const Database& db, const HumanoidMap& m, RoleFrames& r, std::vector<std::string>& notes) {
  const int frames = db.frame_count();
  if (frames <= 0) return;
  const int J = db.joint_count();
  const int step = std::max(1, frames / 1500);
  const auto& L = m.limb[Left];
  const auto& R = m.limb[Right];
  struct Item {
    Quat* frame;
    int joint;
    bool use_left;  // feet and toes: the secondary axis is the body's left
    Vec3 sum = Vec3::Zero();
    std::string name;
  };
  std::vector<Item> items;
  items.push_back({&r.pelvis_frame, m.pelvis, false, Vec3::Zero(), "pelvis"});
  items.push_back({&r.head_frame, m.head, false, Vec3::Zero(), "head"});
  for (size_t i = 0; i + 1 < r.axial.size(); ++i)  // the pelvis's bone towards the spine, the spine and neck
    items.push_back({&r.axial_frame[i], r.axial[i], false, Vec3::Zero(), "spine/neck"});
  for (int side : {Left, Right})
    for (int role : {Clavicle, Hand, Foot, Toe})
      if (m.limb[side][role] >= 0)
        items.push_back({&r.limb_frame[side][role], m.limb[side][role], role == Foot || role == Toe, Vec3::Zero(),
                         std::string(side_name(side)) + " " + limb_role_name(role)});
  std::vector<double> pos(static_cast<size_t>(J) * 3), rot(static_cast<size_t>(J) * 4);
  int n = 0;
  for (int f = 0; f < frames; f += step) {
    forward_kinematics(db, f, false, pos.data(), rot.data());
    auto P = [&](int j) { return load_vec3(&pos[static_cast<size_t>(j) * 3]); };
    const Vec3 up = (P(m.head) - P(m.pelvis)).normalized();
    Vec3 left = P(L[Thigh]) - P(R[Thigh]);
    if (L[UpperArm] >= 0 && R[UpperArm] >= 0) left += P(L[UpperArm]) - P(R[UpperArm]);
    left -= up * up.dot(left);
    if (left.norm() < r.eps) continue;
    left.normalize();
    const Vec3 forward = left.cross(up);
    for (Item& it : items) {
      const Quat q = load_quat(&rot[static_cast<size_t>(it.joint) * 4]);
      it.sum += q.conjugate() * (it.use_left ? left : forward);
    }
    ++n;
  }
  if (n == 0) return;
  for (Item& it : items) {
    const Vec3 primary = *it.frame * Vec3::UnitX();
    const Vec3 s = it.sum - primary * primary.dot(it.sum);
    // A consistent direction over the motion (not a joint that spins).
    if (s.norm() < 0.5 * n) {
      notes.push_back(it.name + " twist: inconsistent over the motion; rest axis kept");
      continue;
    }
    *it.frame = bone_frame(primary, s, *it.frame * Vec3::UnitZ());
  }
}

// How one target joint gets its world rotation.
struct JointPlan {
  enum Kind { Rest, Copy, Direct, Blend } kind = Rest;
  int a = -1, b = -1;      // source joints
  double alpha = 0.0;      // blend weight of b
  Quat fa, fb;             // source bone frames (Direct: fa = F_s * F_t^T)
  Quat ft_inv;             // F_t^T (Blend)
};

void plan_axial(const RoleFrames& src, const RoleFrames& tgt, const HumanoidMap& sm, const HumanoidMap& tm,
                std::vector<JointPlan>& plan, std::vector<std::string>& pairs, const Skeleton& ss, const Skeleton& ts) {
  // Anchors shared by both: pelvis, chest (when both have one), head.
  auto anchors_of = [](const HumanoidMap& m, const RoleFrames& r, bool with_chest) {
    std::vector<size_t> idx{0};
    if (with_chest && m.chest >= 0) {
      for (size_t i = 0; i < r.axial.size(); ++i) {
        if (r.axial[i] == m.chest) idx.push_back(i);
      }
    }
    idx.push_back(r.axial.size() - 1);
    return idx;
  };
  const bool chest = sm.chest >= 0 && tm.chest >= 0;
  const auto sa = anchors_of(sm, src, chest), ta = anchors_of(tm, tgt, chest);
  for (size_t seg = 0; seg + 1 < ta.size(); ++seg) {
    const size_t s0 = sa[seg], s1 = sa[seg + 1], t0 = ta[seg], t1 = ta[seg + 1];
    const double sl = src.arc[s1] - src.arc[s0], tl = tgt.arc[t1] - tgt.arc[t0];
    // Source nodes s0 .. s1-1 at the middle of their arc interval (fraction of the segment).
    std::vector<double> mids;
    for (size_t i = s0; i < s1; ++i) {
      mids.push_back(sl > 0 ? (0.5 * (src.arc[i] + src.arc[i + 1]) - src.arc[s0]) / sl : 0.5);
    }
    for (size_t i = t0 + 1; i < t1; ++i) {
      const double u = tl > 0 ? (0.5 * (tgt.arc[i] + tgt.arc[i + 1]) - tgt.arc[t0]) / tl : 0.5;
      size_t k = 0;
      while (k + 1 < mids.size() && mids[k + 1] <= u) ++k;
      double alpha = 0.0;
      if (k + 1 < mids.size() && u > mids[k]) alpha = (u - mids[k]) / std::max(1e-12, mids[k + 1] - mids[k]);
      const size_t ka = s0 + k, kb = std::min(s0 + k + 1, s1 - 1);
      JointPlan& p = plan[tgt.axial[i]];
      p.kind = JointPlan::Blend;
      p.a = src.axial[ka];
      p.b = src.axial[kb];
      p.alpha = std::clamp(alpha, 0.0, 1.0);
      p.fa = src.axial_frame[ka];
      p.fb = src.axial_frame[kb];
      p.ft_inv = tgt.axial_frame[i].conjugate();
      pairs.push_back(ts.joints[tgt.axial[i]].name + " <- " + ss.joints[p.a].name +
                      (p.a != p.b ? "/" + ss.joints[p.b].name + " " + std::to_string(p.alpha).substr(0, 4) : "") +
                      " (spine chain)");
    }
  }
}


// World positions (frames x K x 3) of the foot/toe joints and of their End
// Sites, the points a floor is detected from.
std::vector<double> foot_points_from(const Skeleton& s, const std::vector<int>& joints, const double* pos,
                                     const double* rot, int frames, const std::vector<int>& col, int J) {
  std::vector<std::pair<int, bool>> points;
  for (int j : joints) {
    points.emplace_back(j, false);
    if (s.joints[j].has_end_site) points.emplace_back(j, true);
  }
  std::vector<double> out(static_cast<size_t>(frames) * points.size() * 3);
  for (int f = 0; f < frames; ++f) {
    for (size_t k = 0; k < points.size(); ++k) {
      const auto [j, tip] = points[k];
      Vec3 p = load_vec3(pos + (static_cast<size_t>(f) * J + col[j]) * 3);
      if (tip) p += load_quat(rot + (static_cast<size_t>(f) * J + col[j]) * 4) * s.joints[j].end_site;
      store_vec3(p, &out[(static_cast<size_t>(f) * points.size() + k) * 3]);
    }
  }
  return out;
}

std::vector<int> all_points(const std::vector<double>& points, const Take& take) {
  std::vector<int> idx(points.size() / (3 * static_cast<size_t>(std::max(1, take.frame_count))));
  for (size_t k = 0; k < idx.size(); ++k) idx[k] = static_cast<int>(k);
  return idx;
}

}  // namespace

std::vector<Vec3> rest_positions(const Skeleton& s) {
  std::vector<Vec3> pos(s.joints.size());
  for (int j = 0; j < s.size(); ++j) {
    const int p = s.joints[j].parent;
    pos[j] = s.joints[j].offset + (p >= 0 ? pos[p] : Vec3::Zero());
  }
  return pos;
}

double leg_length(const Skeleton& s, const HumanoidMap& m) {
  const auto P = rest_positions(s);
  double sum = 0.0;
  int n = 0;
  for (const auto& S : m.limb) {
    if (S[Thigh] < 0 || S[Shin] < 0 || S[Foot] < 0) continue;
    sum += (P[S[Shin]] - P[S[Thigh]]).norm() + (P[S[Foot]] - P[S[Shin]]).norm();
    ++n;
  }
  require(n > 0 && sum > 0.0, "skeleton '" + s.joints[0].name + "' has legs of zero length");
  return sum / n;
}

namespace {

// What the phases of one retarget share: the two sides, their role frames,
// the joint plan, and the world positions/rotations kept per frame for the
// joints the floor, contacts and leg IK need (columns, not the whole skeleton).
struct RetargetJob {
  RetargetJob(const Database& src_db, const HumanoidMap& src_map, const RetargetTarget& tgt_side,
              const RetargetOptions& opts, const RetargetCalibration* cal = nullptr)
      : source(src_db), sm(src_map), target(tgt_side), options(opts), calibration(cal), ss(src_db.skeleton),
        ts(tgt_side.skeleton), tm(tgt_side.map) {}
  const Database& source;
  const HumanoidMap& sm;
  const RetargetTarget& target;
  const RetargetOptions& options;
  const RetargetCalibration* calibration;  // twists measured elsewhere (null: measured in `source`)
  const Skeleton& ss;
  const Skeleton& ts;
  const HumanoidMap& tm;
  RoleFrames src, tgt;
  double src_leg = 0, tgt_leg = 0, ratio = 0;
  std::vector<JointPlan> plan;
  std::vector<int> sfeet, tfeet;                // foot and toe joints of each side
  std::vector<int> scol, tcol, sjoints, tjoints;  // joint -> column (-1 none), column -> joint
  int SC = 0, TC = 0;
  std::vector<double> tpos, spos, trot, srot;   // frames x columns x 3 / 4
  RetargetInfo info;
  Database out;
};

void check_inputs(const RetargetJob& job) {
  // Structure checks only: Database::validate() also scans every value and
  // costs more than the retargeting itself.
  const Database& source = job.source;
  source.skeleton.validate();
  require(source.fps > 0.0 && !source.takes.empty() && source.frame_count() > 0,
          "retarget: the source database has no frames");
  require(source.rotations.size() == static_cast<size_t>(source.frame_count()) * source.joint_count() * 4 &&
              source.translations.size() == static_cast<size_t>(source.frame_count()) * source.joint_count() * 3,
          "retarget: source frame buffers do not match its skeleton");
  job.ts.validate();
  validate_humanoid(job.ss, job.sm);
  validate_humanoid(job.ts, job.tm);
}

// The twists of both sides, the source's measured in `motion`, the
// target's in its own motion when it has one.
void measure_twists(RetargetJob& job, const Database& motion) {
  RetargetInfo& info = job.info;
  const RetargetTarget& target = job.target;
  const bool target_motion = target.motion && target.motion->skeleton.same_topology(job.ts) &&
                             target.motion->frame_count() > 0;
  if (job.options.hinge_twist) {
    std::vector<std::string> notes;
    apply_hinge_twist(motion, job.sm, job.src, notes);
    for (auto& n : notes) info.doubtful.push_back("source " + n);
    if (target_motion) {
      notes.clear();
      apply_hinge_twist(*target.motion, job.tm, job.tgt, notes);
      for (auto& n : notes) info.doubtful.push_back("target " + n);
    }
  }
  if (job.options.motion_twist && target_motion) {  // both sides or neither: a one-sided twist would turn bones
    std::vector<std::string> notes;
    apply_motion_twist(motion, job.sm, job.src, notes);
    for (auto& n : notes) info.doubtful.push_back("source " + n);
    notes.clear();
    apply_motion_twist(*target.motion, job.tm, job.tgt, notes);
    for (auto& n : notes) info.doubtful.push_back("target " + n);
  }
}

RoleTwist twist_of(const RoleFrames& r) {
  RoleTwist t;
  t.pelvis = r.pelvis_frame;
  t.head = r.head_frame;
  t.axial = r.axial_frame;
  t.limb = r.limb_frame;
  return t;
}

void set_twist(RoleFrames& r, const RoleTwist& t) {
  r.pelvis_frame = t.pelvis;
  r.head_frame = t.head;
  r.axial_frame = t.axial;
  r.limb_frame = t.limb;
}

// Role frames of both sides, twisted by the hinges and the motion when
// asked: the calibration's twists, or measured in the source itself.
void make_role_frames(RetargetJob& job) {
  job.src = make_frames(job.ss, job.sm);
  job.tgt = make_frames(job.ts, job.tm);
  if (!job.calibration) {
    measure_twists(job, job.source);
    return;
  }
  set_twist(job.src, job.calibration->source);
  set_twist(job.tgt, job.calibration->target);
  job.info.doubtful.insert(job.info.doubtful.end(), job.calibration->doubtful.begin(),
                           job.calibration->doubtful.end());
}

// Plan every target joint: roles directly, the spine chain blended, other
// joints copied from a same-named source joint or kept at rest.
void plan_joints(RetargetJob& job) {
  const Skeleton &ss = job.ss, &ts = job.ts;
  const HumanoidMap &sm = job.sm, &tm = job.tm;
  const RoleFrames &src = job.src, &tgt = job.tgt;
  RetargetInfo& info = job.info;
  const int TJ = ts.size(), SJ = ss.size();
  std::vector<JointPlan>& plan = job.plan;
  plan.assign(TJ, JointPlan{});
  auto direct = [&](int t, int s, const Quat& fs, const Quat& ft, const std::string& role) {
    if (t < 0 || s < 0) return;
    plan[t].kind = JointPlan::Direct;
    plan[t].a = s;
    plan[t].fa = (fs * ft.conjugate()).normalized();
    info.pairs.push_back(ts.joints[t].name + " <- " + ss.joints[s].name + " (" + role + ")");
  };
  direct(tm.pelvis, sm.pelvis, src.pelvis_frame, tgt.pelvis_frame, "pelvis");
  if (tm.chest >= 0 && sm.chest >= 0) {
    const size_t si = std::find(src.axial.begin(), src.axial.end(), sm.chest) - src.axial.begin();
    const size_t ti = std::find(tgt.axial.begin(), tgt.axial.end(), tm.chest) - tgt.axial.begin();
    direct(tm.chest, sm.chest, src.axial_frame[si], tgt.axial_frame[ti], "chest");
  }
  direct(tm.head, sm.head, src.head_frame, tgt.head_frame, "head");
  for (int side : {Left, Right}) {
    for (int role = 0; role < kLimbRoleCount; ++role) {
      direct(tm.limb[side][role], sm.limb[side][role], src.limb_frame[side][role], tgt.limb_frame[side][role],
             std::string(side_name(side)) + " " + limb_role_name(role));
    }
  }
  plan_axial(src, tgt, sm, tm, plan, info.pairs, ss, ts);
  std::set<int> src_used;
  for (const auto& p : plan) {
    if (p.a >= 0) src_used.insert(p.a);
    if (p.b >= 0) src_used.insert(p.b);
  }
  const auto src_roles = sm.mapped_joints();
  const std::set<int> src_role_set(src_roles.begin(), src_roles.end());
  for (int t = 0; t < TJ; ++t) {
    if (plan[t].kind != JointPlan::Rest) continue;
    const int s = ss.find(ts.joints[t].name);
    if (s >= 0 && !src_role_set.count(s)) {
      plan[t].kind = JointPlan::Copy;
      plan[t].a = s;
      src_used.insert(s);
      info.unmapped_target.push_back(ts.joints[t].name + " (copies the same-named source joint)");
    } else {
      info.unmapped_target.push_back(ts.joints[t].name);
    }
  }
  for (int s = 0; s < SJ; ++s) {
    if (!src_used.count(s)) info.unmapped_source.push_back(ss.joints[s].name);
  }
}

// The columns kept per frame: source feet; target feet, pelvis parent and
// the legs with their parents. Allocates the column buffers.
void choose_columns(RetargetJob& job, int frames) {
  const Skeleton& ts = job.ts;
  const HumanoidMap &sm = job.sm, &tm = job.tm;
  for (int side : {Left, Right}) {
    for (int role : {Foot, Toe}) {
      if (sm.limb[side][role] >= 0) job.sfeet.push_back(sm.limb[side][role]);
      if (tm.limb[side][role] >= 0) job.tfeet.push_back(tm.limb[side][role]);
    }
  }
  job.scol.assign(job.ss.size(), -1);
  job.tcol.assign(ts.size(), -1);
  auto keep = [](std::vector<int>& col, std::vector<int>& list, int j) {
    if (j >= 0 && col[j] < 0) {
      col[j] = static_cast<int>(list.size());
      list.push_back(j);
    }
  };
  for (int j : job.sfeet) keep(job.scol, job.sjoints, j);
  for (int j : job.tfeet) keep(job.tcol, job.tjoints, j);
  keep(job.tcol, job.tjoints, ts.joints[tm.pelvis].parent);
  for (int side : {Left, Right}) {
    for (int role : {Thigh, Shin, Foot}) keep(job.tcol, job.tjoints, tm.limb[side][role]);
    keep(job.tcol, job.tjoints, ts.joints[tm.limb[side][Thigh]].parent);
  }
  const int SC = job.SC = static_cast<int>(job.sjoints.size()), TC = job.TC = static_cast<int>(job.tjoints.size());
  job.tpos.resize(static_cast<size_t>(frames) * TC * 3);
  job.spos.resize(static_cast<size_t>(frames) * SC * 3);
  job.trot.resize(static_cast<size_t>(frames) * TC * 4);
  job.srot.resize(static_cast<size_t>(frames) * SC * 4);
}

// Target poses of frames [begin, end) from the plan (and the kept columns of both sides).
void pose_frames(RetargetJob& job, int begin, int end) {
  const Database& source = job.source;
  const Skeleton& ts = job.ts;
  const int TJ = ts.size(), SJ = job.ss.size(), SC = job.SC, TC = job.TC;
  const int tpelvis = job.tm.pelvis, spelvis = job.sm.pelvis;
  Database& out = job.out;
  std::vector<Quat> Rs(SJ), Rt(TJ);
  std::vector<double> sp_all(static_cast<size_t>(SJ) * 3), sr_all(static_cast<size_t>(SJ) * 4);
  std::vector<Vec3> Pt(TJ);
  for (int f = begin; f < end; ++f) {
    const double* sp = sp_all.data();
    forward_kinematics(source, f, false, sp_all.data(), sr_all.data());
    for (int j = 0; j < SJ; ++j) Rs[j] = load_quat(&sr_all[static_cast<size_t>(j) * 4]);
    for (int c = 0; c < SC; ++c) {
      std::copy_n(&sp_all[static_cast<size_t>(job.sjoints[c]) * 3], 3, &job.spos[(static_cast<size_t>(f) * SC + c) * 3]);
      std::copy_n(&sr_all[static_cast<size_t>(job.sjoints[c]) * 4], 4, &job.srot[(static_cast<size_t>(f) * SC + c) * 4]);
    }
    for (int t = 0; t < TJ; ++t) {
      const JointPlan& p = job.plan[t];
      const int parent = ts.joints[t].parent;
      const Quat pr = parent >= 0 ? Rt[parent] : Quat::Identity();
      Quat local = Quat::Identity();
      switch (p.kind) {
        case JointPlan::Rest: local = Quat::Identity(); Rt[t] = pr; break;
        case JointPlan::Copy:
          local = load_quat(source.rotation(f, p.a));
          Rt[t] = (pr * local).normalized();
          break;
        case JointPlan::Direct:
          Rt[t] = (Rs[p.a] * p.fa).normalized();
          local = pr.conjugate() * Rt[t];
          break;
        case JointPlan::Blend:
          Rt[t] = (slerp_shortest(Rs[p.a] * p.fa, Rs[p.b] * p.fb, p.alpha) * p.ft_inv).normalized();
          local = pr.conjugate() * Rt[t];
          break;
      }
      store_quat(local.normalized(), out.rotation(f, t));
      Vec3 tr = ts.joints[t].offset;
      if (t == tpelvis) {
        const Vec3 want = job.ratio * load_vec3(sp + 3 * spelvis);
        tr = parent >= 0 ? Vec3(pr.conjugate() * (want - Pt[parent])) : want;
      }
      store_vec3(tr, out.translation(f, t));
      Pt[t] = parent >= 0 ? Vec3(Pt[parent] + pr * tr) : tr;
      if (job.tcol[t] >= 0) {
        store_vec3(Pt[t], &job.tpos[(static_cast<size_t>(f) * TC + job.tcol[t]) * 3]);
        store_quat(Rt[t], &job.trot[(static_cast<size_t>(f) * TC + job.tcol[t]) * 4]);
      }
    }
  }
}

void pose_all_frames(RetargetJob& job, int frames) {
  const int threads = std::min(thread_count(job.options.threads), frames / 256 + 1);
  parallel_chunks(static_cast<size_t>(frames), threads, [&job](int, size_t begin, size_t end) {
    pose_frames(job, static_cast<int>(begin), static_cast<int>(end));
  });
}

// Floors, per take: the source's floor is reported; the target is shifted
// onto its own floor when asked.
void place_on_floors(RetargetJob& job) {
  const Skeleton& ts = job.ts;
  const int TJ = ts.size(), SC = job.SC, TC = job.TC, tpelvis = job.tm.pelvis;
  std::vector<char> below_pelvis(TJ, 0);
  for (int t = 0; t < TJ; ++t) below_pelvis[t] = is_ancestor(ts, tpelvis, t);
  const int pelvis_parent = ts.joints[tpelvis].parent;
  for (const Take& take : job.out.takes) {
    const double* sp = &job.spos[static_cast<size_t>(take.first_frame) * SC * 3];
    const std::vector<double> sfoot = foot_points_from(
        job.ss, job.sfeet, sp, &job.srot[static_cast<size_t>(take.first_frame) * SC * 4], take.frame_count, job.scol, SC);
    job.info.source_floor.push_back(detect_floor(sfoot.data(), take.frame_count,
                                                 static_cast<int>(sfoot.size()) / (3 * take.frame_count),
                                                 all_points(sfoot, take), job.source.fps, job.src_leg));
    double shift = 0.0;
    if (job.options.place_on_floor) {
      const double* tp = &job.tpos[static_cast<size_t>(take.first_frame) * TC * 3];
      const double* tq = &job.trot[static_cast<size_t>(take.first_frame) * TC * 4];
      const std::vector<double> tfoot = foot_points_from(ts, job.tfeet, tp, tq, take.frame_count, job.tcol, TC);
      shift = -detect_floor(tfoot.data(), take.frame_count, static_cast<int>(tfoot.size()) / (3 * take.frame_count),
                            all_points(tfoot, take), job.source.fps, job.tgt_leg);
    }
    job.info.floor_shift.push_back(shift);
    if (shift == 0.0) continue;
    for (int f = take.first_frame; f < take.first_frame + take.frame_count; ++f) {
      const Quat pr = pelvis_parent >= 0
                          ? load_quat(&job.trot[(static_cast<size_t>(f) * TC + job.tcol[pelvis_parent]) * 4])
                          : Quat::Identity();
      double* tr = job.out.translation(f, tpelvis);
      store_vec3(load_vec3(tr) + pr.conjugate() * Vec3(0.0, shift, 0.0), tr);
      for (int c = 0; c < TC; ++c) {
        if (below_pelvis[job.tjoints[c]]) job.tpos[(static_cast<size_t>(f) * TC + c) * 3 + 1] += shift;
      }
    }
  }
}

// The strongest plant weight at frame f (1 inside a contact interval,
// smoothstep down over `blend` frames around it) and that plant's goal.
double plant_weight(int f, const std::vector<std::pair<int, int>>& intervals, const std::vector<Vec3>& plant, int blend,
                    Vec3& goal) {
  double w = 0.0;
  for (size_t k = 0; k < intervals.size(); ++k) {
    const auto [a, b] = intervals[k];
    double wk = 0.0;
    if (f >= a && f <= b) {
      wk = 1.0;
    } else {
      const int d = f < a ? a - f : f - b;
      if (d <= blend) {
        const double x = 1.0 - static_cast<double>(d) / (blend + 1);
        wk = x * x * (3.0 - 2.0 * x);
      }
    }
    if (wk > w) {
      w = wk;
      goal = plant[k];
    }
  }
  return w;
}

// Leg IK of one side over one take, holding the target ankle still while
// the source foot is planted.
void foot_ik_take(RetargetJob& job, int side, size_t ti, const Vec3& hinge_local, int blend) {
  const Skeleton& ts = job.ts;
  const int T = job.tm.limb[side][Thigh], S = job.tm.limb[side][Shin], Fo = job.tm.limb[side][Foot];
  const int SC = job.SC, TC = job.TC;
  const Take& take = job.out.takes[ti];
  const double* sp = &job.spos[static_cast<size_t>(take.first_frame) * SC * 3];
  const auto flags = foot_contacts(sp, take.frame_count, SC, job.scol[job.sm.limb[side][Foot]], job.info.source_floor[ti],
                                   job.source.fps, job.src_leg, job.options.contacts);
  const auto intervals = contact_intervals(flags);
  std::vector<Vec3> plant;
  for (const auto& [a, b] : intervals) {
    Vec3 sum = Vec3::Zero();
    for (int f = a; f <= b; ++f)
      sum += load_vec3(&job.tpos[(static_cast<size_t>(take.first_frame + f) * TC + job.tcol[Fo]) * 3]);
    plant.push_back(sum / (b - a + 1));
  }
  for (int f = 0; f < take.frame_count; ++f) {
    Vec3 goal;
    const double w = plant_weight(f, intervals, plant, blend, goal);
    if (w <= 0.0) continue;
    const size_t g = static_cast<size_t>(take.first_frame + f);
    auto P = [&](int j) { return load_vec3(&job.tpos[(g * TC + job.tcol[j]) * 3]); };
    auto Rw = [&](int j) { return load_quat(&job.trot[(g * TC + job.tcol[j]) * 4]); };
    const Vec3 ankle = P(Fo);
    const Vec3 want = ankle + w * (goal - ankle);
    Quat du, dl;
    two_bone_ik(P(T), P(S), ankle, want, Rw(T) * hinge_local, &du, &dl);
    const int tp = ts.joints[T].parent;
    const Quat parent = tp >= 0 ? Rw(tp) : Quat::Identity();
    const Quat rt = (du * Rw(T)).normalized(), rs = (dl * Rw(S)).normalized();
    store_quat((parent.conjugate() * rt).normalized(), job.out.rotation(take.first_frame + f, T));
    store_quat((rt.conjugate() * rs).normalized(), job.out.rotation(take.first_frame + f, S));
    store_quat((rs.conjugate() * Rw(Fo)).normalized(), job.out.rotation(take.first_frame + f, Fo));
    ++job.info.ik_frames;
  }
}

void foot_ik(RetargetJob& job) {
  const int blend = static_cast<int>(std::lround(job.options.contacts.blend_time * job.source.fps));
  const Skeleton& ts = job.ts;
  for (int side : {Left, Right}) {
    const int T = job.tm.limb[side][Thigh], S = job.tm.limb[side][Shin], Fo = job.tm.limb[side][Foot];
    if (ts.joints[S].parent != T || ts.joints[Fo].parent != S) {
      job.info.doubtful.push_back(std::string("target ") + side_name(side) +
                                  " leg: joints between thigh, shin and foot; foot IK skipped");
      continue;
    }
    const Vec3 hinge_local = job.tgt.limb_frame[side][Thigh] * Vec3::UnitZ();
    for (size_t ti = 0; ti < job.out.takes.size(); ++ti) foot_ik_take(job, side, ti, hinge_local, blend);
  }
}

bool same_roles(const HumanoidMap& a, const HumanoidMap& b) {
  return a.pelvis == b.pelvis && a.chest == b.chest && a.head == b.head && a.spine == b.spine && a.neck == b.neck &&
         a.limb == b.limb;
}

// Same joint names and parents, rest offsets within `tol`. (End sites may
// differ: a crowd's skeleton made from arrays has none; the calibration's
// bone frames, measured with the reference's, are the ones used.)
bool same_rest(const Skeleton& a, const Skeleton& b, double tol) {
  if (a.size() != b.size()) return false;
  for (int j = 0; j < a.size(); ++j) {
    const Joint &x = a.joints[j], &y = b.joints[j];
    if (x.name != y.name || x.parent != y.parent || (x.offset - y.offset).norm() > tol) return false;
  }
  return true;
}

void check_calibration(const RetargetJob& job) {
  const RetargetCalibration& c = *job.calibration;
  const auto fits = [](const Skeleton& s, const HumanoidMap& m, const Skeleton& cs, const HumanoidMap& cm) {
    return same_rest(s, cs, 1e-6 * std::max(1e-9, leg_length(s, m))) && same_roles(m, cm);
  };
  require(fits(job.ss, job.sm, c.source_skeleton, c.source_map),
          "retarget: the calibration was measured on another source skeleton or role mapping ('" +
              c.source_skeleton.joints[0].name + "', " + std::to_string(c.source_skeleton.size()) +
              " joints); calibrate on this source's skeleton and mapping");
  require(fits(job.ts, job.tm, c.target_skeleton, c.target_map),
          "retarget: the calibration was measured for another target skeleton or role mapping ('" +
              c.target_skeleton.joints[0].name + "', " + std::to_string(c.target_skeleton.size()) +
              " joints); calibrate for this target");
  require(c.hinge_twist == job.options.hinge_twist && c.motion_twist == job.options.motion_twist,
          "retarget: the calibration was measured with other twist options (hinge_twist, motion_twist); "
          "calibrate with the options of the call");
}

// Per target joint: whether `plan` moves it in `reference`: every role
// joint, and a copied joint whose source joint's local rotation leaves the
// rest pose in some frame (a joint kept at rest never moves).
std::vector<char> moving_joints(const Database& reference, const std::vector<JointPlan>& plan) {
  std::vector<char> moving(plan.size(), 0);
  const int frames = reference.frame_count();
  for (size_t t = 0; t < plan.size(); ++t) {
    const JointPlan& p = plan[t];
    if (p.kind == JointPlan::Direct || p.kind == JointPlan::Blend) moving[t] = 1;
    if (p.kind != JointPlan::Copy) continue;
    for (int f = 0; f < frames && !moving[t]; ++f) {
      const Quat q = load_quat(reference.rotation(f, p.a)).normalized();
      moving[t] = std::abs(std::abs(q.w()) - 1.0) > 1e-9;
    }
  }
  return moving;
}

}  // namespace

RetargetCalibration calibrate_retarget(const Database& reference, const HumanoidMap& sm, const RetargetTarget& target,
                                       const RetargetOptions& options) {
  RetargetJob job(reference, sm, target, options);
  check_inputs(job);
  make_role_frames(job);
  plan_joints(job);
  RetargetCalibration c;
  c.source_skeleton = reference.skeleton;
  c.target_skeleton = target.skeleton;
  c.source_map = sm;
  c.target_map = target.map;
  c.hinge_twist = options.hinge_twist;
  c.motion_twist = options.motion_twist;
  c.source = twist_of(job.src);
  c.target = twist_of(job.tgt);
  c.target_moving = moving_joints(reference, job.plan);
  c.doubtful = std::move(job.info.doubtful);
  c.reference_frames = reference.frame_count();
  return c;
}

Database retarget(const Database& source, const HumanoidMap& sm, const RetargetTarget& target,
                  const RetargetOptions& options, RetargetInfo* info_out, const RetargetCalibration* calibration) {
  RetargetJob job(source, sm, target, options, calibration);
  check_inputs(job);
  if (calibration) check_calibration(job);
  job.info.doubtful = sm.doubtful;
  for (const auto& d : job.tm.doubtful) job.info.doubtful.push_back("target: " + d);
  make_role_frames(job);
  job.src_leg = leg_length(job.ss, sm);
  job.tgt_leg = leg_length(job.ts, job.tm);
  job.ratio = job.tgt_leg / job.src_leg;
  job.info.leg_ratio = job.ratio;
  plan_joints(job);

  Database& out = job.out;
  out.skeleton = job.ts;
  out.fps = source.fps;
  out.position_mode = target.position_mode;
  out.takes = source.takes;
  const int frames = source.frame_count();
  out.resize_frames(frames);
  choose_columns(job, frames);
  pose_all_frames(job, frames);
  place_on_floors(job);
  if (options.foot_ik) foot_ik(job);
  if (info_out) *info_out = std::move(job.info);
  return std::move(job.out);
}

}  // namespace mp
