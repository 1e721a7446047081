// Turn search (segment_turns.h): for a turn point of a connection, the
// nearest poses of other connections of the tile that stand and head where
// it does and leave through another exit.
//
// Samples are bucketed by ground point and heading (cells of the two
// tolerances), so a turn point looks at the 3 x 3 x 3 buckets around it
// only; the distance stops as soon as it passes the threshold, and the
// joints' rotation rates to the next library frame are tabled per frame,
// and each library frame's distance terms are computed once per search.
#include "runtime/segment_turns.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <unordered_map>

#include "common/error.h"
#include "motion/frame_distance.h"
#include "motion/quatf.h"

namespace mp {

namespace {

constexpr double kPi = 3.14159265358979323846;

double wrap_angle(double a) {
  a += kPi;
  if (a >= 0 && a < 2 * kPi) return a - kPi;  // fmod would return a itself: skip the call (the usual case)
  a = std::fmod(a, 2 * kPi);
  if (a < 0) a += 2 * kPi;
  return a - kPi;
}

// Rotation vector [rad] taking q to q_next, in q's own frame.
rt::V3 rate_of(const float* q, const float* q_next) {
  rt::Q4 d = rt::mul(rt::conj(rt::load_q(q)), rt::load_q(q_next));
  if (d.w < 0) d = {-d.w, -d.x, -d.y, -d.z};
  return rt::log_q(d);  // axis * angle
}

std::int64_t bucket_key(std::int64_t ix, std::int64_t iy, std::int64_t ih) {
  return (ix * 4099 + iy) * 4099 + ih;
}

}  // namespace

SegmentTurns::SegmentTurns(const Library& lib, const std::vector<int>& patches, const SegmentTurnParams& params)
    : lib_(&lib), params_(params) {
  const SegmentTurnParams& p = params_;
  require(std::isfinite(p.position_tolerance) && p.position_tolerance > 0 && p.position_tolerance <= 1,
          "segment turns: position_tolerance must be in (0, 1] metres");
  require(std::isfinite(p.heading_tolerance) && p.heading_tolerance > 0 && p.heading_tolerance <= 1,
          "segment turns: heading_tolerance must be in (0, 1] radians");
  require(std::isfinite(p.threshold) && p.threshold > 0, "segment turns: threshold must be > 0 weighted radians");
  require(p.stride >= 1 && p.min_tail >= 1, "segment turns: stride and min_tail must be >= 1 frames");
  require(std::isfinite(p.velocity_weight) && p.velocity_weight >= 0 && std::isfinite(p.root_velocity_weight) &&
              p.root_velocity_weight >= 0,
          "segment turns: velocity weights must be >= 0");
  const LibraryMotion& mo = lib.motion;
  const Skeleton& sk = mo.skeleton;
  const int J = sk.size(), pelvis = sk.pelvis();
  // The frame distance's own weights (motion/frame_distance.h), the pelvis first (parents come first).
  const std::vector<double> w = default_joint_weights(sk);
  for (int j = 0; j < J; ++j)
    if (w[static_cast<size_t>(j)] > 0) {
      joints_.push_back(j);
      weights_.push_back(w[static_cast<size_t>(j)]);
    }
  require(!joints_.empty() && joints_.front() == pelvis, "segment turns: the skeleton's joints are not parents-first");
  // Per frame the weighted joints' rotations; the pelvis as the chain from
  // joint 0 (relative to the pelvis ground frame), i.e. without its heading.
  std::vector<int> chain;
  for (int j = pelvis; j >= 0; j = sk.joints[static_cast<size_t>(j)].parent) chain.insert(chain.begin(), j);
  const size_t F = static_cast<size_t>(mo.frame_count()), n = joints_.size();
  rot_.resize(F * n * 4);
  for (size_t f = 0; f < F; ++f) {
    const float* q = &mo.rotations[f * static_cast<size_t>(J) * 4];
    rt::Q4 c{};
    for (int j : chain) c = rt::mul(c, rt::load_q(q + 4 * j));
    rt::store_q(rt::normalized(c), &rot_[f * n * 4]);
    for (size_t a = 1; a < n; ++a) std::copy(q + 4 * joints_[a], q + 4 * joints_[a] + 4, &rot_[(f * n + a) * 4]);
  }
  rate_.assign(F * n * 3, 0.0f);
  const float fps = static_cast<float>(mo.fps);
  for (size_t f = 0; f + 1 < F; ++f)
    for (size_t a = 0; a < n; ++a) {
      const rt::V3 r = rate_of(&rot_[(f * n + a) * 4], &rot_[((f + 1) * n + a) * 4]) * fps;
      rt::store_v(r, &rate_[(f * n + a) * 3]);
    }
  term_slot_.assign(F, -1);
  heading_bins_ = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::floor(2 * kPi / p.heading_tolerance)));
  buckets_.resize(lib.patches.size());
  for (int pi : patches) {
    require(pi >= 0 && static_cast<size_t>(pi) < lib.patches.size() && is_floor_patch(lib.patches[static_cast<size_t>(pi)].kind),
            "segment turns: patch " + std::to_string(pi) + " is not a floor patch of the library");
    if (buckets_[static_cast<size_t>(pi)].target.empty()) bucket_patch(pi);
  }
}

void SegmentTurns::ground_velocity(const RootSample* s, const RootSample* sn, double& vx, double& vy) const {
  // In the sample's heading frame [m/s].
  const double dx = sn->x - s->x, dy = sn->y - s->y, c = std::cos(s->yaw), si = std::sin(s->yaw);
  vx = (c * dx + si * dy) * lib_->motion.fps;
  vy = (-si * dx + c * dy) * lib_->motion.fps;
}

FrameFeatures<float> SegmentTurns::features(const RootSample* s, const float* velocity, std::vector<float>& scratch) const {
  const size_t n = joints_.size();
  const size_t f = static_cast<size_t>(s->frame), f_next = static_cast<size_t>(s[1].frame);
  const float* rate = &rate_[f * n * 3];
  if (f_next != f + 1) {  // the next played frame is not the next library frame: its rates now
    scratch.resize(n * 3);
    const float fps = static_cast<float>(lib_->motion.fps);
    for (size_t k = 0; k < n; ++k)
      rt::store_v(rate_of(&rot_[(f * n + k) * 4], &rot_[(f_next * n + k) * 4]) * fps, &scratch[3 * k]);
    rate = scratch.data();
  }
  return {&rot_[f * n * 4], rate, velocity};
}

void SegmentTurns::velocity_of(const RootSample* s, float* v) const {
  double vx, vy;
  ground_velocity(s, s + 1, vx, vy);
  v[0] = static_cast<float>(vx);  // in float, as the search's bucketed targets hold them
  v[1] = static_cast<float>(vy);
  v[2] = 0.0f;  // (samples carry the ground path only)
}

double SegmentTurns::distance(int patch, int a, int i, int b, int j) const {
  const Patch& p = lib_->patches[static_cast<size_t>(patch)];
  const Connection& ca = p.connections[static_cast<size_t>(a)];
  const Connection& cb = p.connections[static_cast<size_t>(b)];
  require(i >= 0 && i + 1 < ca.sample_count && j >= 0 && j + 1 < cb.sample_count,
          "segment turns: sample index outside the connection (needs a next sample)");
  const RootSample* sa = &p.samples[static_cast<size_t>(ca.first_sample + i)];
  const RootSample* sb = &p.samples[static_cast<size_t>(cb.first_sample + j)];
  float va[3], vb[3];
  velocity_of(sa, va);
  velocity_of(sb, vb);
  std::vector<float> scratch_a, scratch_b;
  const double d2 = frame_distance2(features(sa, va, scratch_a), features(sb, vb, scratch_b), weights_.data(),
                                    static_cast<int>(joints_.size()), params_.velocity_weight,
                                    params_.root_velocity_weight, 1e300);
  return std::sqrt(d2);
}

bool SegmentTurns::is_turn_point(int patch, int conn, int i) const {
  if (buckets_[static_cast<size_t>(patch)].target.empty()) return false;
  const Connection& cn = lib_->patches[static_cast<size_t>(patch)].connections[static_cast<size_t>(conn)];
  return i >= params_.stride && i % params_.stride == 0 && i + params_.min_tail < cn.sample_count;
}

const std::vector<SegmentTurn>& SegmentTurns::at(int patch, int conn, int i) {
  static const std::vector<SegmentTurn> kNone;
  if (!is_turn_point(patch, conn, i)) return kNone;
  const std::int64_t key = (static_cast<std::int64_t>(patch) << 44) | (static_cast<std::int64_t>(conn) << 20) | i;
  auto it = found_.find(key);
  if (it == found_.end()) it = found_.emplace(key, search(patch, conn, i, true)).first;
  return it->second;
}

std::int64_t SegmentTurns::bucket_of(const RootSample& s, int dx, int dy, int dh) const {
  const double pt = params_.position_tolerance;
  const std::int64_t nh = heading_bins_;
  const std::int64_t ix = static_cast<std::int64_t>(std::floor(s.x / pt)) + 2048 + dx;
  const std::int64_t iy = static_cast<std::int64_t>(std::floor(s.y / pt)) + 2048 + dy;
  const std::int64_t h = std::min<std::int64_t>(
      nh - 1, static_cast<std::int64_t>((wrap_angle(s.yaw) + kPi) / (2 * kPi) * static_cast<double>(nh)));
  return bucket_key(ix, iy, ((h + dh) % nh + nh) % nh);
}

void SegmentTurns::bucket_patch(int patch) {
  // Targets: samples j of B with j >= 1 and min_tail samples after it (B plays on).
  const Patch& p = lib_->patches[static_cast<size_t>(patch)];
  std::vector<std::pair<std::int64_t, Target>> keyed;
  for (size_t c = 0; c < p.connections.size(); ++c) {
    const Connection& cn = p.connections[c];
    for (std::int32_t j = 1; j + params_.min_tail < cn.sample_count; ++j) {
      const RootSample* s = &p.samples[static_cast<size_t>(cn.first_sample + j)];
      double vx, vy;
      ground_velocity(s, s + 1, vx, vy);
      // What the search reads per target kept here, not looked up in the patch's samples (cache misses).
      const std::int32_t side = static_cast<std::int32_t>(p.exits[static_cast<size_t>(cn.exit)].side) & 3;
      const std::int32_t frame = s[1].frame == s->frame + 1 ? s->frame : -1;
      keyed.push_back({bucket_of(*s, 0, 0, 0), Target{s->x, s->y, s->yaw, static_cast<float>(vx), static_cast<float>(vy),
                                                      static_cast<std::int32_t>(c), j, cn.exit, side, frame}});
    }
  }
  std::sort(keyed.begin(), keyed.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first < b.first
                              : a.second.conn != b.second.conn ? a.second.conn < b.second.conn : a.second.sample < b.second.sample;
  });
  Buckets& b = buckets_[static_cast<size_t>(patch)];
  b.target.reserve(keyed.size());
  for (size_t q = 0; q < keyed.size(); ++q) {
    if (q == 0 || keyed[q].first != keyed[q - 1].first) b.range[keyed[q].first] = {static_cast<std::int32_t>(q), 0};
    b.target.push_back(keyed[q].second);
    b.range[keyed[q].first].second = static_cast<std::int32_t>(q + 1);
  }
}

std::vector<SegmentTurn> SegmentTurns::search(int patch, int conn, int i, bool keep_terms) {
  const Patch& p = lib_->patches[static_cast<size_t>(patch)];
  const Buckets& bk = buckets_[static_cast<size_t>(patch)];
  const double pt = params_.position_tolerance, ht = params_.heading_tolerance, limit2 = params_.threshold * params_.threshold;
  const Connection& ca = p.connections[static_cast<size_t>(conn)];
  const RootSample* sa = &p.samples[static_cast<size_t>(ca.first_sample + i)];
  float va[3];
  velocity_of(sa, va);
  std::vector<float> scratch_a, scratch_b;
  const FrameFeatures<float> fa = features(sa, va, scratch_a);
  const int n = static_cast<int>(joints_.size());
  const double nu = params_.velocity_weight, mu = params_.root_velocity_weight;
  auto nearer = [](const SegmentTurn& x, const SegmentTurn& y) {
    return x.distance != y.distance ? x.distance < y.distance
                                    : x.to_conn != y.to_conn ? x.to_conn < y.to_conn : x.to_sample < y.to_sample;
  };
  // The nearest per side of the tile the turn leaves through (B's exit
  // side; on A's own side another exit than A's): a turn is for going
  // somewhere else, and the nearest poses all lead through A's side.
  SegmentTurn best[4];
  bool have[4] = {false, false, false, false};
  const int dh_reach = heading_bins_ >= 3 ? 1 : 0;  // fewer than 3 heading bins: each looked at once
  static constexpr int kOrder[3] = {0, -1, 1};       // own bucket first: near poses tighten the bound early
  for (int dx : kOrder)
    for (int dy : kOrder)
      for (int dh : kOrder) {
        if (dh != 0 && dh_reach == 0) continue;
        auto it = bk.range.find(bucket_of(*sa, dx, dy, dh));
        if (it == bk.range.end()) continue;
        for (std::int32_t q = it->second.first; q < it->second.second; ++q) {
          const Target& tg = bk.target[static_cast<size_t>(q)];
          const double ex = tg.x - sa->x, ey = tg.y - sa->y;
          if (ex * ex + ey * ey >= pt * pt || std::abs(wrap_angle(tg.yaw - sa->yaw)) >= ht) continue;
          if (tg.exit == ca.exit) continue;  // the same way out: nothing to turn for
          const std::int32_t b = tg.conn, j = tg.sample;
          const int side = tg.side;
          double lim = limit2;
          if (have[side]) {  // (the hair of slack keeps exact ties for `nearer`)
            const double own = best[side].distance;
            lim = std::min(lim, own * own * (1 + 1e-6));
          }
          const float vb[3] = {tg.vx, tg.vy, 0.0f};
          double d2;
          if (keep_terms && tg.frame >= 0) {  // the common case: this frame's kept terms
            d2 = kept_distance2(fa, tg.frame, vb, lim);
          } else {
            const RootSample* sb = &p.samples[static_cast<size_t>(p.connections[static_cast<size_t>(b)].first_sample + j)];
            d2 = frame_distance2(fa, features(sb, vb, scratch_b), weights_.data(), n, nu, mu, lim);
          }
          if (d2 >= lim || d2 >= limit2) continue;
          const SegmentTurn cand{i, b, j, static_cast<float>(std::sqrt(d2))};
          if (!have[side] || nearer(cand, best[side])) {
            best[side] = cand;
            have[side] = true;
          }
        }
      }
  forget_terms();
  std::vector<SegmentTurn> out;
  for (int side = 0; side < 4; ++side)
    if (have[side]) out.push_back(best[side]);
  std::sort(out.begin(), out.end(), nearer);
  return out;
}


double SegmentTurns::kept_distance2(const FrameFeatures<float>& fa, std::int32_t f, const float* vb, double lim2) {
  const size_t n = joints_.size();
  std::int32_t& slot = term_slot_[static_cast<size_t>(f)];
  if (slot < 0) {
    slot = static_cast<std::int32_t>(term_frame_.size());
    term_frame_.push_back(f);
    term_count_.push_back(0);
    term_prefix_.push_back(0.0);
    terms_.resize(term_frame_.size() * n);
  }
  // The terms' own running sum: the distance's partial sums, which start
  // from the velocity term (>= 0), are never below it (rounding is
  // monotonic), so once it passes lim2 the sample is out without the sum.
  double& prefix = term_prefix_[static_cast<size_t>(slot)];
  if (prefix > lim2) return prefix;
  double* term = &terms_[static_cast<size_t>(slot) * n];
  std::int32_t& computed = term_count_[static_cast<size_t>(slot)];
  const float* rot_b = &rot_[static_cast<size_t>(f) * n * 4];
  const float* rate_b = &rate_[static_cast<size_t>(f) * n * 3];
  const double nu2 = params_.velocity_weight * params_.velocity_weight;
  // frame_distance2's sum, term after term in its order, each term computed once.
  double sum = root_velocity_term(fa.root_velocity, vb, params_.root_velocity_weight);
  for (std::int32_t k = 0; k < static_cast<std::int32_t>(n) && sum <= lim2; ++k) {
    if (k == computed) {
      term[k] = frame_distance_term(fa.rotations + 4 * k, rot_b + 4 * k, fa.angular_velocities + 3 * k, rate_b + 3 * k,
                                    weights_[static_cast<size_t>(k)], nu2);
      prefix += term[k];
      ++computed;
    }
    sum += term[k];
  }
  return sum;
}

void SegmentTurns::forget_terms() {
  for (std::int32_t f : term_frame_) term_slot_[static_cast<size_t>(f)] = -1;
  term_frame_.clear();
  term_count_.clear();
  term_prefix_.clear();
  terms_.clear();
}

std::vector<SegmentTurn> SegmentTurns::at_reference(int patch, int conn, int i) {
  if (!is_turn_point(patch, conn, i)) return {};
  return search(patch, conn, i, false);
}

}  // namespace mp
