// Pose synthesis (phase 2 of Crowd::step): every output frame of every
// character from its segments, with the discontinuities smoothed away.
//
// Root (joint 0): world transform = tile instance (cell origin) o RootSample
// (pelvis ground pose: x, y, yaw) o LibraryMotion joint 0 (rotation and
// offset relative to the pelvis ground frame). Other joints: the library's
// local rotations of the played frame.
//
// The body is blended at the pelvis (Skeleton::pelvis()), not at joint 0:
// some skeletons put joint 0 far from the body (Bandai Namco joint_Root sits
// metres away), and offsets on a long lever would swing the body. The chain
// from joint 0 down to the pelvis plays its source rotations; joint 0's
// world transform is recovered from the blended pelvis pose; a floor-reference
// root (floor_root.h) is instead put under the pelvis, turned with the heading.
//
// Smoothing = inertialization by a decaying offset (after Bollo 2016 and
// Holden's spring-based formulation): where the played source frame is not
// the previous one + 1 (a junction between connections, or a jump inside
// one), the output would pop. Instead, the offset between where the output
// was heading (previous output extrapolated by its velocity) and the new
// source pose is added to the new source, and decays to zero with a
// critically damped spring of half-life `blend_halflife` (default 0.07 s:
// ~94 % gone after 0.28 s). Into a bridge or a prop patch (cut at a looser
// pose threshold than the tiles' similarity) the window is chosen per
// junction from the offset (blend_window.h): that half-life where the pose
// difference is small, longer where the blend would add more acceleration
// than the library's motion shows. Offsets are rotation vectors per joint (joint 0 in world space) and
// a vector for the root position.
#include "runtime/crowd_synthesis.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include "runtime/offset_blend.h"

namespace mp {

using rt::Q4;
using rt::V3;

namespace {

// q and -q are the same rotation: keep q on the side of `prev` (if any).
inline void keep_hemisphere(float* q, const float* prev) {
  if (prev && q[0] * prev[0] + q[1] * prev[1] + q[2] * prev[2] + q[3] * prev[3] < 0)
    for (int i = 0; i < 4; ++i) q[i] = -q[i];
}

inline void decay(float* x, float* v, float y, float dt, float eydt) {
  // Critically damped spring towards 0, exact step of length dt (eydt = exp(-y dt)).
  for (int i = 0; i < 3; ++i) {
    const float j1 = v[i] + x[i] * y;
    x[i] = eydt * (x[i] + j1 * dt);
    v[i] = eydt * (v[i] - j1 * y * dt);
  }
}

}  // namespace

// Synthesis state of a posed character, held only while it is posed (its
// arrays in one heap block).
struct PoseSynthesis::Blend {
  explicit Blend(int J)
      : data(new float[static_cast<size_t>(J) * 8 + static_cast<size_t>(J + 1) * 6]()),
        prev(data.get()),
        prev2(prev + 4 * J),
        off_x(prev2 + 4 * J),
        off_v(off_x + 3 * (J + 1)) {}
  std::unique_ptr<float[]> data;
  float* prev;                    // J x 4 last two output rotations (slot 0: pelvis world), swapped each frame
  float* prev2;
  float* off_x;                   // (J + 1) x 3: rotation offsets, then root position offset
  float* off_v;                   // their velocities
  std::int32_t prev_frame = -2;   // library frame played at the previous output frame
  std::int32_t out_count = 0;     // output frames since the state was (re)started
  bool active = false;
  float age = 0;
  float rate = 0, eydt = 1, settle = 0;  // spring rate of the current junction's window [1/s], exp(-rate dt), its end [s]
  float prev_pos[3] = {0, 0, 0}, prev2_pos[3] = {0, 0, 0};  // pelvis world position
  float prev_root[4] = {1, 0, 0, 0};    // joint 0 world rotation output last frame
  // Floor-reference root: heading correction output at the last two frames, its offset and offset velocity.
  float prev_turn = 0, prev2_turn = 0, turn_x = 0, turn_v = 0;
  Meter meter, unlocked_meter;          // the output, and the output before foot locking
  std::vector<LegLock> legs;            // foot lock per leg
};

namespace {

// Frames synthesised before their feet are locked (lock_later): a bound on the scratch held for them.
constexpr int kLockBlock = 32;

}  // namespace

// Per-thread buffers of one frame (and of the frames kept for the lock).
struct PoseSynthesis::Scratch {
  Scratch(int J, size_t legs, bool lock_later_)
      : src(static_cast<size_t>(J) * 4), nxt(static_cast<size_t>(J) * 4), own_out(static_cast<size_t>(J) * 4),
        pos(static_cast<size_t>(J)), world(static_cast<size_t>(J)), lock_later(lock_later_),
        lock4(lock_later_ ? J : 0, lock_later_ ? legs : 0) {
    if (!lock_later) return;
    kept_frames.resize(kLockBlock);
    kept_prev.resize(static_cast<size_t>(kLockBlock) * static_cast<size_t>(J) * 4);
  }
  std::vector<float> src, nxt, own_out;
  float* out = nullptr;  // J x 4: the frame's row of the caller's array, or own_out when there is none
  std::vector<V3> pos;
  std::vector<Q4> world;
  // lock_later: the feet are locked a block of frames after they were
  // synthesised (nothing reads the caller's rows before run() ends: no
  // statistics of the locked pose), four frames at once (lock_feet4).
  bool lock_later;
  struct KeptFrame {
    std::int32_t frame;  // library frame played
    V3 root;             // joint 0's world position
    float* row;          // the output row (the unlocked pose until locked)
    bool has_prev;       // the previous output frame's pose is kept (PrevPose)
    V3 prev_pelvis;
  };
  std::vector<KeptFrame> kept_frames;
  std::vector<float> kept_prev;  // per kept frame J x 4: the previous frame's unlocked pose (PoseSynthesis::prev_slots_)
  int kept = 0;
  LockScratch lock4;
};

void SynthesisStats::merge(const SynthesisStats& o) {
  all.merge(o.all);
  props.merge(o.props);
  unlocked.merge(o.unlocked);
  for (int i = 0; i < kMotionKinds; ++i) {
    kind[i].merge(o.kind[i]);
    unlocked_kind[i].merge(o.unlocked_kind[i]);
  }
  jumps += o.jumps;
  locked_leg_frames += o.locked_leg_frames;
}

PoseSynthesis::PoseSynthesis(const Library& lib, const MeasureParams& measure_params, int characters, double halflife,
                             bool measure, const FootLockParams& foot_lock)
    : lib_(&lib), J_(lib.motion.skeleton.size()), smooth_(halflife > 0), measure_(measure) {
  const LibraryMotion& mo = lib.motion;
  dt_ = static_cast<float>(1.0 / mo.fps);
  setup_ = make_measure_setup(mo, measure_params);
  if (smooth_) window_ = make_blend_window(lib, setup_, halflife);
  lock_ = make_foot_lock(lib, setup_, foot_lock);
  floor_root_ = detect_floor_root(mo, setup_.offsets);
  if (floor_root_.active) floor_root_.heading_offset = heading_corrections(lib);
  // Joints from joint 0 (exclusive) down to the pelvis (inclusive), top-down.
  for (int j = mo.skeleton.pelvis(); j > 0; j = mo.skeleton.joints[static_cast<size_t>(j)].parent)
    chain_.insert(chain_.begin(), j);
  on_chain_.assign(static_cast<size_t>(J_), 0);
  for (int j : chain_) on_chain_[static_cast<size_t>(j)] = 1;
  for (int j = 0; j < J_; ++j) {
    joints_.push_back(j);
    if (!on_chain_[static_cast<size_t>(j)]) blended_.push_back(j);
  }
  prev_slots_.push_back(0);
  for (const std::vector<int>& way : lock_.pelvis_to_ankle)
    for (int j : way)
      if (std::find(prev_slots_.begin(), prev_slots_.end(), j) == prev_slots_.end()) prev_slots_.push_back(j);
  // Blend states are allocated when a character is first synthesised (a
  // crowd posing a subset holds them for that subset only).
  blend_.resize(static_cast<size_t>(characters));
  played_.assign(static_cast<size_t>(characters), -2);
}

std::unique_ptr<PoseSynthesis::Blend> PoseSynthesis::make_blend() const {
  auto b = std::make_unique<Blend>(J_);
  b->meter = Meter(&setup_);
  b->unlocked_meter = Meter(&setup_);
  b->legs.assign(lock_.legs.size(), LegLock{});
  return b;
}

PoseSynthesis::~PoseSynthesis() = default;

std::int32_t PoseSynthesis::played_frame(int k) const { return played_[static_cast<size_t>(k)]; }

std::size_t PoseSynthesis::held_bytes() const {
  const std::size_t arrays = (static_cast<size_t>(J_) * 8 + static_cast<size_t>(J_ + 1) * 6) * sizeof(float);
  std::size_t bytes = blend_.capacity() * sizeof(blend_[0]) + played_.capacity() * sizeof(played_[0]);
  for (const auto& b : blend_)
    if (b)
      bytes += sizeof(Blend) + arrays + b->meter.held_bytes() + b->unlocked_meter.held_bytes() +
               b->legs.capacity() * sizeof(LegLock);
  return bytes;
}

void PoseSynthesis::restart() {
  // Nobody was synthesised: everybody starts again from the source pose, and
  // a restarted state is a fresh one, so nothing needs to be held.
  std::fill(played_.begin(), played_.end(), -2);
  for (auto& b : blend_) b.reset();
}

void PoseSynthesis::restart(int k) {
  // Nothing of the old state is read after a restart (out_count 0), so it can go.
  blend_[static_cast<size_t>(k)].reset();
  played_[static_cast<size_t>(k)] = -2;
}

inline void PoseSynthesis::chain_of(const float* q, Q4& C, V3& d) const {
  C = Q4{};
  d = V3{};
  for (int j : chain_) {
    d = d + rt::rotate(C, setup_.offsets[static_cast<size_t>(j)]);
    C = rt::mul(C, rt::load_q(q + 4 * j));
  }
}

inline void PoseSynthesis::to_pelvis(float* q, V3& root) const {
  Q4 C;
  V3 d;
  chain_of(q, C, d);
  const Q4 r0 = rt::load_q(q);
  root = root + rt::rotate(r0, d);
  rt::store_q(rt::mul(r0, C), q);
}

inline void PoseSynthesis::source_pose(const SampleSpan& sp, const RootSample& rs, float* q, V3& root) const {
  // Tile connections: offset by the cell; patch connections: placed by the
  // part's PlacedPart; bridges: already in the world frame.
  const LibraryMotion& mo = lib_->motion;
  const int J = J_;
  const size_t f = static_cast<size_t>(rs.frame);
  const float* r = &mo.rotations[f * static_cast<size_t>(J) * 4];
  std::copy(r, r + 4 * J, q);
  const Q4 yaw = rt::yaw_q(rs.yaw + sp.rot);
  rt::store_q(rt::mul(yaw, rt::load_q(q)), q);
  double gx, gy;
  sp.world(rs, gx, gy);
  const V3 ground{static_cast<float>(gx), static_cast<float>(gy), 0};
  root = ground + rt::rotate(yaw, rt::load_v(&mo.root_offsets[f * 3]));
}

// The floor-reference root's heading correction for sample i of the span
// (FloorRoot::heading_offset of its frame), inertialized like the joints:
// where the played frame jumps, the offset from the previous output
// extrapolated decays with the same spring, so joint 0 never snaps.
inline float PoseSynthesis::floor_root_turn(Blend& b, const SampleSpan& sp, int i, bool discontinuous) const {
  const bool smooth = smooth_;
  const float y = b.rate, dt = dt_, eydt = b.eydt;
  const std::vector<float>& table = floor_root_.heading_offset;
  auto at = [&](int frame) { return frame >= 0 && static_cast<size_t>(frame) < table.size() ? table[static_cast<size_t>(frame)] : 0.0f; };
  const int frame = sp.samples[i].frame;
  const float src = at(frame);
  if (b.out_count == 0) b.turn_x = b.turn_v = 0;
  if (smooth && b.out_count >= 1 && discontinuous) {
    const float w_old = b.out_count >= 2 ? b.prev_turn - b.prev2_turn : 0.0f;
    const bool next = i + 1 < sp.count && sp.samples[i + 1].frame == frame + 1;
    const float w_new = next ? at(frame + 1) - src : w_old;
    b.turn_x = b.prev_turn + w_old - src;
    b.turn_v = (w_old - w_new) / dt;
  } else if (smooth) {
    const float j1 = b.turn_v + b.turn_x * y;
    b.turn_x = eydt * (b.turn_x + j1 * dt);
    b.turn_v = eydt * (b.turn_v - j1 * y * dt);
  }
  const float turn = src + (smooth ? b.turn_x : 0.0f);
  b.prev2_turn = b.out_count >= 1 ? b.prev_turn : turn;
  b.prev_turn = turn;
  return turn;
}

inline void PoseSynthesis::start_offsets(Blend& b, Scratch& s, const SampleSpan& sp, int i, const V3& root,
                                         bool prop) const {
  const int J = J_;
  const float dt = dt_;
  const RootSample& rs = sp.samples[i];
  // Velocity of the new source (next played frame if it follows in the
  // capture; otherwise assume it matches the old one, i.e. no velocity offset).
  bool have_next = false;
  V3 root_next;
  if (i + 1 < sp.count) {
    const RootSample& rn = sp.samples[i + 1];
    if (rn.frame == rs.frame + 1) {
      source_pose(sp, rn, s.nxt.data(), root_next);
      to_pelvis(s.nxt.data(), root_next);
      have_next = true;
    }
  }
  const bool two = b.out_count >= 2;
  for (int j = 0; j < J; ++j) {
    if (on_chain_[static_cast<size_t>(j)]) continue;  // plays its source rotation
    const Q4 p1 = rt::load_q(&b.prev[static_cast<size_t>(4 * j)]);
    const Q4 p2 = two ? rt::load_q(&b.prev2[static_cast<size_t>(4 * j)]) : p1;
    const V3 w_old = rt::log_q(rt::mul(p1, rt::conj(p2)));  // per frame
    const Q4 pred = rt::mul(rt::exp_q(w_old), p1);
    const Q4 qs = rt::load_q(&s.src[static_cast<size_t>(4 * j)]);
    const V3 x = rt::log_q(rt::mul(pred, rt::conj(qs)));
    const V3 w_new = have_next ? rt::log_q(rt::mul(rt::load_q(&s.nxt[static_cast<size_t>(4 * j)]), rt::conj(qs))) : w_old;
    rt::store_v(x, &b.off_x[static_cast<size_t>(3 * j)]);
    // The output is exp(offset) * source, so the source's turn w_new shows
    // turned by the offset, and the offset's rate turns exp(offset) by its
    // Jacobian (blend_window.h offset_rate_for_turn). At prop joins offsets
    // reach 90 degrees (a knee), where w_old - w_new left a velocity jump;
    // tile offsets are small, and tile junctions keep their output bit for bit.
    const V3 dw = prop && have_next ? offset_rate_for_turn(x, w_old - rt::rotate(rt::exp_q(x), w_new)) : w_old - w_new;
    rt::store_v(dw * (1.0f / dt), &b.off_v[static_cast<size_t>(3 * j)]);
  }
  const V3 r1 = rt::load_v(b.prev_pos), r2 = two ? rt::load_v(b.prev2_pos) : r1;
  const V3 v_old = r1 - r2;
  const V3 v_new = have_next ? root_next - root : v_old;
  rt::store_v(r1 + v_old - root, &b.off_x[static_cast<size_t>(3 * J)]);
  rt::store_v((v_old - v_new) * (1.0f / dt), &b.off_v[static_cast<size_t>(3 * J)]);
  b.rate = prop ? junction_rate(window_, b.off_x, b.off_v, J, on_chain_.data()) : window_.base_rate;
  b.eydt = std::exp(-b.rate * dt);
  b.settle = 20.0f * 0.69314718056f / b.rate;  // 10 half-lives
  b.active = true;
  b.age = 0;
}

inline void PoseSynthesis::decay_offsets(Blend& b) const {
  // Locals: the offsets are floats too, so members would be reloaded after every store.
  const float y = b.rate, dt = dt_, eydt = b.eydt;
  const int J = J_;
  for (int j = 0; j <= J; ++j)
    decay(&b.off_x[static_cast<size_t>(3 * j)], &b.off_v[static_cast<size_t>(3 * j)], y, dt, eydt);
  b.age += dt;
  if (b.age > b.settle) b.active = false;
}

inline void PoseSynthesis::blend_output(Blend& b, Scratch& s, const SampleSpan& sp, int i, bool discontinuous, V3& root,
                                 Q4& pelvis_rot, V3& pelvis_pos) const {
  const int J = J_;
  float* const out = s.out;
  // Output = source + offset, kept in the previous frame's hemisphere
  // (out[0] holds the pelvis world rotation until joint 0 is recovered).
  const float* prev = b.out_count >= 1 ? b.prev : nullptr;
  if (b.active) {
    rt::blend_offsets(blended_.data(), static_cast<int>(blended_.size()), s.src.data(), b.off_x, prev, out);
    // The chain plays its source rotations.
    rt::keep_sources(chain_.data(), static_cast<int>(chain_.size()), s.src.data(), prev, out);
  } else {
    rt::keep_sources(joints_.data(), J, s.src.data(), prev, out);
  }
  if (b.active) root = root + rt::load_v(&b.off_x[static_cast<size_t>(3 * J)]);
  // Keep the blended pelvis pose for the next frame's prediction, then
  // recover joint 0: R0 = Rp * C^-1, P0 = Pp - R0 d.
  pelvis_rot = rt::load_q(out);
  pelvis_pos = root;
  if (floor_root_.active) {
    // A floor-reference root follows the character (floor_root.h).
    const float turn = floor_root_turn(b, sp, i, discontinuous);
    root = place_floor_root(floor_root_, setup_.offsets, pelvis_rot, pelvis_pos, turn, out);
    keep_hemisphere(&out[0], b.out_count >= 1 ? b.prev_root : nullptr);
    const size_t first = static_cast<size_t>(4 * floor_root_.chain.front());
    keep_hemisphere(&out[first], b.out_count >= 1 ? b.prev + first : nullptr);
  } else {
    Q4 C;
    V3 d;
    chain_of(out, C, d);
    Q4 r0 = rt::normalized(rt::mul(pelvis_rot, rt::conj(C)));
    if (b.out_count >= 1 && r0.w * b.prev_root[0] + r0.x * b.prev_root[1] + r0.y * b.prev_root[2] + r0.z * b.prev_root[3] < 0)
      r0 = {-r0.w, -r0.x, -r0.y, -r0.z};
    rt::store_q(r0, out);
    root = pelvis_pos - rt::rotate(r0, d);
  }
}

inline void PoseSynthesis::remember(Blend& b, const Scratch& s, const Q4& pelvis_rot, const V3& pelvis_pos, int frame) const {
  std::swap(b.prev, b.prev2);
  std::copy(s.out, s.out + 4 * J_, b.prev);
  rt::store_q(pelvis_rot, b.prev);
  std::copy(s.out, s.out + 4, b.prev_root);
  std::copy(b.prev_pos, b.prev_pos + 3, b.prev2_pos);
  rt::store_v(pelvis_pos, b.prev_pos);
  b.prev_frame = frame;
  ++b.out_count;
}

namespace {

// Statistics slot of a segment kind: tile, bridge (in or out), prop patch.
inline int kind_slot(SegKind k) { return k == SegKind::Tile ? kTileKind : k == SegKind::Patch ? kPatchKind : kBridgeKind; }
inline bool is_transition(const Library& lib, const Move& m) {
  return m.kind == SegKind::Tile && lib.patches[static_cast<size_t>(m.patch)].kind == PatchKind::Transition;
}

}  // namespace

inline void PoseSynthesis::lock_output(Blend& b, Scratch& s, int frame, const V3& root, bool have_fk,
                                       SynthesisStats& stats) const {
  if (!feet_need_lock(lock_, b.legs, frame)) return;
  if (!have_fk) leg_positions(lock_, setup_, b.legs, frame, root, s.out, s.pos.data(), s.world.data());
  // b.prev2: the previous output frame's unlocked pose (remember() ran), slot 0 the pelvis world rotation.
  const PrevPose prev{b.out_count >= 2 ? b.prev2 : nullptr, rt::load_v(b.prev2_pos)};
  const int changed = lock_feet(lock_, setup_, b.legs, frame, s.pos.data(), s.world.data(), s.out, prev);
  stats.locked_leg_frames += changed;
  if (changed && measure_) world_positions(setup_, root, s.out, s.pos.data(), s.world.data());
}

inline void PoseSynthesis::keep_for_lock(const Blend& b, Scratch& s, int frame, const V3& root) const {
  // b.prev2: the previous output frame's unlocked pose (remember() ran); what lock_feet's PrevPose reads of it.
  Scratch::KeptFrame& kf = s.kept_frames[static_cast<size_t>(s.kept)];
  kf = {frame, root, s.out, b.out_count >= 2, rt::load_v(b.prev2_pos)};
  float* const prev = &s.kept_prev[static_cast<size_t>(s.kept) * static_cast<size_t>(J_) * 4];
  for (int j : prev_slots_) std::copy_n(b.prev2 + 4 * j, 4, prev + 4 * j);
  ++s.kept;
}

void PoseSynthesis::lock_kept(Blend& b, Scratch& s, SynthesisStats& stats) const {
  const int n = s.kept;
  s.kept = 0;
  for (int i0 = 0; i0 < n; i0 += 4) {
    const int m = std::min(4, n - i0);
    int frames[4];
    float* rows[4];
    V3 roots[4];
    PrevPose prev[4];
    for (int i = 0; i < m; ++i) {
      const Scratch::KeptFrame& kf = s.kept_frames[static_cast<size_t>(i0 + i)];
      frames[i] = kf.frame;
      rows[i] = kf.row;
      roots[i] = kf.root;
      const float* prev_rot = &s.kept_prev[static_cast<size_t>(i0 + i) * static_cast<size_t>(J_) * 4];
      prev[i] = PrevPose{kf.has_prev ? prev_rot : nullptr, kf.prev_pelvis};
    }
    stats.locked_leg_frames += lock_feet4(lock_, setup_, b.legs, frames, m, rows, roots, prev, s.lock4);
  }
}

void PoseSynthesis::run_character(const World& w, const std::vector<CrowdSegment>& win, int k, int out_row,
                                  std::int64_t t0, int frames, float* rot_out, float* root_out, SynthesisStats& stats,
                                  Scratch& s) {
  const int J = J_;
  std::unique_ptr<Blend>& held = blend_[static_cast<size_t>(k)];
  if (!held) held = make_blend();
  Blend& b = *held;
  size_t wi = 0;
  SampleSpan sp = w.span(win[0].move);
  bool transition = is_transition(*lib_, win[0].move);
  for (int f = 0; f < frames; ++f) {
    const std::int64_t t = t0 + f;
    bool moved = false;
    while (wi + 1 < win.size() && win[wi + 1].start + win[wi + 1].skip <= t) {
      ++wi;
      moved = true;
    }
    if (moved) {
      sp = w.span(win[wi].move);
      transition = is_transition(*lib_, win[wi].move);
    }
    const CrowdSegment& seg = win[wi];
    const int i = static_cast<int>(t - seg.start);
    const RootSample& rs = sp.samples[i];
    const size_t row = static_cast<size_t>(out_row) * static_cast<size_t>(frames) + static_cast<size_t>(f);
    // The pose is built in place in the caller's row (no copy per frame).
    s.out = rot_out ? rot_out + row * static_cast<size_t>(J) * 4 : s.own_out.data();
    V3 root;
    source_pose(sp, rs, s.src.data(), root);
    to_pelvis(s.src.data(), root);
    const bool junction = i == seg.skip;  // (a turn inside a segment starts at its skip)
    const bool jump = !junction && rs.frame != b.prev_frame + 1;
    if (jump) ++stats.jumps;
    const bool discontinuous = junction || jump;
    if (smooth_ && b.out_count >= 1 && discontinuous) start_offsets(b, s, sp, i, root, seg.move.kind != SegKind::Tile);
    else if (b.active) decay_offsets(b);
    Q4 pelvis_rot;
    V3 pelvis_pos;
    blend_output(b, s, sp, i, discontinuous, root, pelvis_rot, pelvis_pos);
    const bool measured_junction = discontinuous && b.out_count >= 1;
    const int slot = kind_slot(seg.move.kind);
    MotionStats* const prop_stats = seg.move.kind != SegKind::Tile ? &stats.props : nullptr;
    // Transition tiles are tiles: their frames count there and apart (a tile move has no prop_stats).
    MotionStats* const apart = transition ? &stats.kind[kTransitionKind] : prop_stats;
    MotionStats* const unlocked_apart = transition ? &stats.unlocked_kind[kTransitionKind] : nullptr;
    if (measure_) world_positions(setup_, root, s.out, s.pos.data(), s.world.data());
    if (measure_ && lock_.enabled)
      b.unlocked_meter.push(s.pos.data(), measured_junction, true, stats.unlocked, &stats.unlocked_kind[slot],
                            unlocked_apart);
    // The blending state is the unlocked pose (locking is a layer on top), so
    // locking off plays exactly as before.
    remember(b, s, pelvis_rot, pelvis_pos, rs.frame);
    if (lock_.enabled && s.lock_later)
      keep_for_lock(b, s, rs.frame, root);
    else if (lock_.enabled)
      lock_output(b, s, rs.frame, root, measure_, stats);

    if (root_out) rt::store_v(root, root_out + row * 3);
    // Frames played in bridges and prop patches are measured apart as well
    // (the meter's pending acceleration lands in the frame after, either way).
    if (measure_) b.meter.push(s.pos.data(), measured_junction, true, stats.all, apart, &stats.kind[slot]);
    if (s.kept == kLockBlock || (s.kept && f + 1 == frames)) lock_kept(b, s, stats);
  }
  played_[static_cast<size_t>(k)] = b.prev_frame;
}

void PoseSynthesis::run(const World& w, const std::vector<std::vector<CrowdSegment>>& window, const std::int32_t* ks,
                        int r0, int r1, std::int64_t t0, int frames, float* rotations, float* roots,
                        SynthesisStats& stats) {
  Scratch s(J_, lock_.legs.size(), lock_.enabled && rotations && !measure_);
  for (int r = r0; r < r1; ++r) {
    const int k = ks ? ks[r] : r;
    run_character(w, window[static_cast<size_t>(k)], k, r, t0, frames, rotations, roots, stats, s);
  }
}

}  // namespace mp
