// Turn search (segment_turns.h): for a turn point of a connection, the
// nearest poses of other connections of the tile that stand and head where
// it does and leave through another exit.
//
// Samples are bucketed by ground point and heading (cells of the two
// tolerances), so a turn point looks at the 3 x 3 x 3 buckets around it
// only; the distance stops as soon as it passes the threshold, and the
// joints' rotation rates to the next library frame are tabled per frame.
#include "runtime/segment_turns.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <unordered_map>

#include "common/error.h"
#include "motion/quatf.h"

namespace mp {

namespace {

constexpr double kPi = 3.14159265358979323846;

double wrap_angle(double a) {
  a = std::fmod(a + kPi, 2 * kPi);
  if (a < 0) a += 2 * kPi;
  return a - kPi;
}

// Square of the angle between two unit quaternions as 4 sin(theta / 4)
// (the chord |q_a -+ q_b| doubled): theta within 0.1 % below 0.3 rad,
// without an acos. = 8 (1 - |q_a . q_b|).
double angle2_between(const float* a, const float* b) {
  const double d = std::abs(static_cast<double>(a[0]) * b[0] + static_cast<double>(a[1]) * b[1] +
                            static_cast<double>(a[2]) * b[2] + static_cast<double>(a[3]) * b[3]);
  return 8.0 * (1.0 - std::min(1.0, d));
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
  // Depth below the pelvis (-1 outside its subtree) and children per joint.
  std::vector<int> depth(static_cast<size_t>(J), -1), children(static_cast<size_t>(J), 0);
  for (int j = 0; j < J; ++j) {
    const int par = sk.joints[static_cast<size_t>(j)].parent;
    if (par >= 0) ++children[static_cast<size_t>(par)];
    if (j == pelvis) depth[static_cast<size_t>(j)] = 0;
    else if (par >= 0 && depth[static_cast<size_t>(par)] >= 0) depth[static_cast<size_t>(j)] = depth[static_cast<size_t>(par)] + 1;
  }
  double sum = 0;
  for (int j = 0; j < J; ++j)
    if (depth[static_cast<size_t>(j)] >= 0 && children[static_cast<size_t>(j)] > 0) {
      joints_.push_back(j);
      weights_.push_back(1.0 / (1.0 + depth[static_cast<size_t>(j)]));
      sum += weights_.back();
    }
  if (joints_.empty() || joints_.front() != pelvis) {  // a lone pelvis: weigh it alone
    joints_.insert(joints_.begin(), pelvis);
    weights_.insert(weights_.begin(), 1.0);
    sum += 1.0;
  }
  for (double& w : weights_) w /= sum;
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
  for (size_t f = 0; f + 1 < F; ++f)
    for (size_t a = 0; a < n; ++a) {
      const rt::V3 w = rate_of(&rot_[(f * n + a) * 4], &rot_[((f + 1) * n + a) * 4]);
      rt::store_v(w, &rate_[(f * n + a) * 3]);
    }
  heading_bins_ = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::floor(2 * kPi / p.heading_tolerance)));
  buckets_.resize(lib.patches.size());
  for (int pi : patches) {
    require(pi >= 0 && static_cast<size_t>(pi) < lib.patches.size() && is_floor_patch(lib.patches[static_cast<size_t>(pi)].kind),
            "segment turns: patch " + std::to_string(pi) + " is not a floor patch of the library");
    if (buckets_[static_cast<size_t>(pi)].target.empty()) bucket_patch(pi);
  }
}

double SegmentTurns::pose_distance2(std::int32_t fa, std::int32_t fa_next, std::int32_t fb, std::int32_t fb_next,
                                    double limit2) const {
  const size_t n = joints_.size();
  const float* a = &rot_[static_cast<size_t>(fa) * n * 4];
  const float* b = &rot_[static_cast<size_t>(fb) * n * 4];
  double d2 = 0;
  for (size_t k = 0; k < n; ++k) {
    d2 += weights_[k] * angle2_between(a + 4 * k, b + 4 * k);
    if (d2 >= limit2) return d2;
  }
  const double nu = params_.velocity_weight * lib_->motion.fps;  // rates per frame -> per second
  if (nu <= 0) return d2;
  // Rates to the next played frame: tabled when it is the next library frame.
  auto rate = [&](std::int32_t f, std::int32_t f_next, size_t k) {
    if (f_next == f + 1) return rt::load_v(&rate_[(static_cast<size_t>(f) * n + k) * 3]);
    return rate_of(&rot_[(static_cast<size_t>(f) * n + k) * 4], &rot_[(static_cast<size_t>(f_next) * n + k) * 4]);
  };
  for (size_t k = 0; k < n; ++k) {
    const rt::V3 dw = rate(fa, fa_next, k) - rate(fb, fb_next, k);
    d2 += nu * nu * weights_[k] * static_cast<double>(rt::dot(dw, dw));
    if (d2 >= limit2) return d2;
  }
  return d2;
}

void SegmentTurns::ground_velocity(const RootSample* s, const RootSample* sn, double& vx, double& vy) const {
  // In the sample's heading frame [m/s].
  const double dx = sn->x - s->x, dy = sn->y - s->y, c = std::cos(s->yaw), si = std::sin(s->yaw);
  vx = (c * dx + si * dy) * lib_->motion.fps;
  vy = (-si * dx + c * dy) * lib_->motion.fps;
}

double SegmentTurns::root_velocity2(const RootSample* a, const RootSample* an, const RootSample* b,
                                    const RootSample* bn) const {
  double ax, ay, bx, by;
  ground_velocity(a, an, ax, ay);
  ground_velocity(b, bn, bx, by);
  // In float, as the search's bucketed targets hold them.
  ax = static_cast<float>(ax), ay = static_cast<float>(ay), bx = static_cast<float>(bx), by = static_cast<float>(by);
  const double mu = params_.root_velocity_weight;
  return mu * mu * ((ax - bx) * (ax - bx) + (ay - by) * (ay - by));
}

double SegmentTurns::distance(int patch, int a, int i, int b, int j) const {
  const Patch& p = lib_->patches[static_cast<size_t>(patch)];
  const Connection& ca = p.connections[static_cast<size_t>(a)];
  const Connection& cb = p.connections[static_cast<size_t>(b)];
  require(i >= 0 && i + 1 < ca.sample_count && j >= 0 && j + 1 < cb.sample_count,
          "segment turns: sample index outside the connection (needs a next sample)");
  const RootSample* sa = &p.samples[static_cast<size_t>(ca.first_sample + i)];
  const RootSample* sb = &p.samples[static_cast<size_t>(cb.first_sample + j)];
  const double d2 = root_velocity2(sa, sa + 1, sb, sb + 1) +
                    pose_distance2(sa->frame, sa[1].frame, sb->frame, sb[1].frame, 1e300);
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
  if (it == found_.end()) it = found_.emplace(key, search(patch, conn, i)).first;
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
      keyed.push_back({bucket_of(*s, 0, 0, 0), Target{s->x, s->y, s->yaw, static_cast<float>(vx), static_cast<float>(vy),
                                                      static_cast<std::int32_t>(c), j}});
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

std::vector<SegmentTurn> SegmentTurns::search(int patch, int conn, int i) const {
  const Patch& p = lib_->patches[static_cast<size_t>(patch)];
  const Buckets& bk = buckets_[static_cast<size_t>(patch)];
  const double pt = params_.position_tolerance, ht = params_.heading_tolerance, limit2 = params_.threshold * params_.threshold;
  const Connection& ca = p.connections[static_cast<size_t>(conn)];
  const RootSample* sa = &p.samples[static_cast<size_t>(ca.first_sample + i)];
  double avx, avy;
  ground_velocity(sa, sa + 1, avx, avy);
  const float fvx = static_cast<float>(avx), fvy = static_cast<float>(avy);  // as the targets store theirs
  avx = fvx;
  avy = fvy;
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
          const std::int32_t b = tg.conn, j = tg.sample;
          const Connection& cb = p.connections[static_cast<size_t>(b)];
          if (cb.exit == ca.exit) continue;  // the same way out: nothing to turn for
          const RootSample* sb = &p.samples[static_cast<size_t>(cb.first_sample + j)];
          const int side = static_cast<int>(p.exits[static_cast<size_t>(cb.exit)].side) & 3;
          double lim = limit2;
          if (have[side]) {  // (the hair of slack keeps exact ties for `nearer`)
            const double own = best[side].distance;
            lim = std::min(lim, own * own * (1 + 1e-6));
          }
          const double mu = params_.root_velocity_weight, dvx = avx - tg.vx, dvy = avy - tg.vy;
          double d2 = mu * mu * (dvx * dvx + dvy * dvy);
          if (d2 >= lim) continue;
          d2 += pose_distance2(sa->frame, sa[1].frame, sb->frame, sb[1].frame, lim - d2);
          if (d2 >= lim || d2 >= limit2) continue;
          const SegmentTurn cand{i, b, j, static_cast<float>(std::sqrt(d2))};
          if (!have[side] || nearer(cand, best[side])) {
            best[side] = cand;
            have[side] = true;
          }
        }
      }
  std::vector<SegmentTurn> out;
  for (int side = 0; side < 4; ++side)
    if (have[side]) out.push_back(best[side]);
  std::sort(out.begin(), out.end(), nearer);
  return out;
}

}  // namespace mp
