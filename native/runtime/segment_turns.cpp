// Turn tables (segment_turns.h): for every turn point of every connection,
// the nearest poses of other connections of the tile that stand and head
// where it does and leave through another exit.
//
// Samples are bucketed by ground point and heading (cells of the two
// tolerances), so a turn point looks at the 3 x 3 x 3 buckets around it
// only; the pose distance stops as soon as it passes the threshold.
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

// Geodesic angle between two unit quaternions [rad].
double angle_between(const float* a, const float* b) {
  const double d = std::abs(static_cast<double>(a[0]) * b[0] + static_cast<double>(a[1]) * b[1] +
                            static_cast<double>(a[2]) * b[2] + static_cast<double>(a[3]) * b[3]);
  return 2.0 * std::acos(std::min(1.0, d));
}

// Rotation vector [rad] taking q to q_next, in q's own frame.
rt::V3 rate_of(const float* q, const float* q_next) {
  rt::Q4 d = rt::mul(rt::conj(rt::load_q(q)), rt::load_q(q_next));
  if (d.w < 0) d = {-d.w, -d.x, -d.y, -d.z};
  return rt::log_q(d) * 2.0f;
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
  require(p.stride >= 1 && p.min_tail >= 1 && p.max_per_point >= 1,
          "segment turns: stride, min_tail and max_per_point must be >= 1");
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
  patches_.resize(lib.patches.size());
  for (int pi : patches) {
    require(pi >= 0 && static_cast<size_t>(pi) < lib.patches.size() && is_floor_patch(lib.patches[static_cast<size_t>(pi)].kind),
            "segment turns: patch " + std::to_string(pi) + " is not a floor patch of the library");
    if (patches_[static_cast<size_t>(pi)].begin.empty()) build_patch(pi);
  }
}

double SegmentTurns::pose_distance2(std::int32_t fa, std::int32_t fa_next, std::int32_t fb, std::int32_t fb_next,
                                    double limit2) const {
  const size_t n = joints_.size();
  const float* a = &rot_[static_cast<size_t>(fa) * n * 4];
  const float* b = &rot_[static_cast<size_t>(fb) * n * 4];
  double d2 = 0;
  for (size_t k = 0; k < n; ++k) {
    const double th = angle_between(a + 4 * k, b + 4 * k);
    d2 += weights_[k] * th * th;
    if (d2 >= limit2) return d2;
  }
  const double nu = params_.velocity_weight * lib_->motion.fps;  // rates per frame -> per second
  if (nu <= 0) return d2;
  const float* an = &rot_[static_cast<size_t>(fa_next) * n * 4];
  const float* bn = &rot_[static_cast<size_t>(fb_next) * n * 4];
  for (size_t k = 0; k < n; ++k) {
    const rt::V3 dw = rate_of(a + 4 * k, an + 4 * k) - rate_of(b + 4 * k, bn + 4 * k);
    d2 += nu * nu * weights_[k] * static_cast<double>(rt::dot(dw, dw));
    if (d2 >= limit2) return d2;
  }
  return d2;
}

double SegmentTurns::root_velocity2(const RootSample* a, const RootSample* an, const RootSample* b,
                                    const RootSample* bn) const {
  // Ground velocity in the sample's heading frame [m/s].
  auto vel = [&](const RootSample* s, const RootSample* sn, double& vx, double& vy) {
    const double dx = sn->x - s->x, dy = sn->y - s->y, c = std::cos(s->yaw), si = std::sin(s->yaw);
    vx = (c * dx + si * dy) * lib_->motion.fps;
    vy = (-si * dx + c * dy) * lib_->motion.fps;
  };
  double ax, ay, bx, by;
  vel(a, an, ax, ay);
  vel(b, bn, bx, by);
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
  const double d2 = pose_distance2(sa->frame, sa[1].frame, sb->frame, sb[1].frame, 1e300) +
                    root_velocity2(sa, sa + 1, sb, sb + 1);
  return std::sqrt(d2);
}

const SegmentTurn* SegmentTurns::begin(int patch, int conn) const {
  const PatchTurns& pt = patches_[static_cast<size_t>(patch)];
  return pt.begin.empty() ? nullptr : pt.turns.data() + pt.begin[static_cast<size_t>(conn)];
}

const SegmentTurn* SegmentTurns::end(int patch, int conn) const {
  const PatchTurns& pt = patches_[static_cast<size_t>(patch)];
  return pt.begin.empty() ? nullptr : pt.turns.data() + pt.begin[static_cast<size_t>(conn) + 1];
}

void SegmentTurns::build_patch(int patch) {
  const Patch& p = lib_->patches[static_cast<size_t>(patch)];
  const SegmentTurnParams& P = params_;
  const double pt = P.position_tolerance, ht = P.heading_tolerance, limit2 = P.threshold * P.threshold;
  const std::int64_t nh = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::floor(2 * kPi / ht)));
  auto hbin = [&](double yaw) { return std::min<std::int64_t>(nh - 1, static_cast<std::int64_t>((wrap_angle(yaw) + kPi) / (2 * kPi) * static_cast<double>(nh))); };
  auto xbin = [&](double v) { return static_cast<std::int64_t>(std::floor(v / pt)) + 2048; };
  // Candidate targets: samples j of B with j + min_tail < count (B plays on), j >= 1.
  std::unordered_map<std::int64_t, std::vector<std::int32_t>> buckets;  // -> (connection, sample index) packed below
  std::vector<std::pair<std::int32_t, std::int32_t>> target;           // (connection, sample index)
  for (size_t c = 0; c < p.connections.size(); ++c) {
    const Connection& cn = p.connections[c];
    for (std::int32_t j = 1; j + P.min_tail < cn.sample_count; ++j) {
      const RootSample& s = p.samples[static_cast<size_t>(cn.first_sample + j)];
      buckets[bucket_key(xbin(s.x), xbin(s.y), hbin(s.yaw))].push_back(static_cast<std::int32_t>(target.size()));
      target.emplace_back(static_cast<std::int32_t>(c), j);
    }
  }
  PatchTurns& out = patches_[static_cast<size_t>(patch)];
  out.begin.assign(p.connections.size() + 1, 0);
  std::vector<SegmentTurn> best;  // per point: nearest per exit
  for (size_t a = 0; a < p.connections.size(); ++a) {
    const Connection& ca = p.connections[a];
    for (std::int32_t i = P.stride; i + P.min_tail < ca.sample_count; i += P.stride) {
      const RootSample* sa = &p.samples[static_cast<size_t>(ca.first_sample + i)];
      const std::int64_t bx = xbin(sa->x), by = xbin(sa->y), bh = hbin(sa->yaw);
      best.clear();
      for (std::int64_t dx = -1; dx <= 1; ++dx)
        for (std::int64_t dy = -1; dy <= 1; ++dy)
          for (std::int64_t dh = -1; dh <= 1; ++dh) {
            if (nh < 3 && dh != 0) continue;  // fewer than 3 heading bins: each seen once
            auto it = buckets.find(bucket_key(bx + dx, by + dy, ((bh + dh) % nh + nh) % nh));
            if (it == buckets.end()) continue;
            for (std::int32_t ti : it->second) {
              const auto [b, j] = target[static_cast<size_t>(ti)];
              const Connection& cb = p.connections[static_cast<size_t>(b)];
              if (cb.exit == ca.exit) continue;  // the same way out: nothing to turn for
              const RootSample* sb = &p.samples[static_cast<size_t>(cb.first_sample + j)];
              const double ex = sb->x - sa->x, ey = sb->y - sa->y;
              if (ex * ex + ey * ey >= pt * pt || std::abs(wrap_angle(sb->yaw - sa->yaw)) >= ht) continue;
              double d2 = root_velocity2(sa, sa + 1, sb, sb + 1);
              if (d2 >= limit2) continue;
              d2 += pose_distance2(sa->frame, sa[1].frame, sb->frame, sb[1].frame, limit2 - d2);
              if (d2 >= limit2) continue;
              const float d = static_cast<float>(std::sqrt(d2));
              auto same = std::find_if(best.begin(), best.end(), [&](const SegmentTurn& t) {
                return p.connections[static_cast<size_t>(t.to_conn)].exit == cb.exit;
              });
              const SegmentTurn cand{i, b, j, d};
              auto nearer = [](const SegmentTurn& x, const SegmentTurn& y) {
                return x.distance != y.distance ? x.distance < y.distance
                                                : x.to_conn != y.to_conn ? x.to_conn < y.to_conn : x.to_sample < y.to_sample;
              };
              if (same == best.end()) best.push_back(cand);
              else if (nearer(cand, *same)) *same = cand;
            }
          }
      std::sort(best.begin(), best.end(), [](const SegmentTurn& x, const SegmentTurn& y) {
        return x.distance != y.distance ? x.distance < y.distance
                                        : x.to_conn != y.to_conn ? x.to_conn < y.to_conn : x.to_sample < y.to_sample;
      });
      if (best.size() > static_cast<size_t>(P.max_per_point)) best.resize(static_cast<size_t>(P.max_per_point));
      out.turns.insert(out.turns.end(), best.begin(), best.end());
    }
    out.begin[a + 1] = static_cast<std::int32_t>(out.turns.size());
  }
  count_ += static_cast<std::int64_t>(out.turns.size());
}

}  // namespace mp
