// Turn search (segment_turns.h): for a turn point of a connection, the
// nearest poses of other connections of the tile that stand and head where
// it does and leave through another exit.
//
// Samples are bucketed by ground point and heading (cells of the two
// tolerances, or of half of them where whole ones would hold many targets),
// so a turn point looks only at the nearby buckets that can hold a target
// within the tolerances; what the scan reads per target
// is 16 bytes (the rest is read for those within the tolerances). A lower
// bound on the joint terms (motion/frame_distance_bound.h, once per library
// frame per search) drops most of those before any exact term; the distance
// stops as soon as it passes the threshold, the joints' rotation rates to
// the next library frame are tabled per frame, and each library frame's
// distance terms are computed once per search.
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

// Nearest first; exact ties by connection, then sample.
bool nearer_turn(const SegmentTurn& x, const SegmentTurn& y) {
  return x.distance != y.distance ? x.distance < y.distance
                                  : x.to_conn != y.to_conn ? x.to_conn < y.to_conn : x.to_sample < y.to_sample;
}

// Distance [cells] from a point at fraction f of its cell to the cell k cells away (0 for its own).
double cell_gap(double f, int k) { return k > 0 ? k - f : k < 0 ? -k - 1 + f : 0.0; }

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
  bound_ = FrameDistanceBound(rot_, rate_, static_cast<int>(n), weights_, p.velocity_weight);
  term_slot_.assign(F, -1);
  gap_search_.assign(F, 0u);
  gap_.assign(F, 0.0f);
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

SegmentTurnList SegmentTurns::at(int patch, int conn, int i, int sides) {
  sides &= kAllTurnSides;
  if (!is_turn_point(patch, conn, i) || sides == 0) return {};
  const std::int64_t key = (static_cast<std::int64_t>(patch) << 44) | (static_cast<std::int64_t>(conn) << 20) | i;
  Found& f = found_[key];
  if (sides & ~f.searched) search(patch, conn, i, true, sides, f);
  return list_of(f, sides);
}

SegmentTurnList SegmentTurns::list_of(const Found& f, int sides) {
  SegmentTurnList out;  // (at most four: kept in order as they are added)
  for (int side = 0; side < 4; ++side) {
    if (!((f.have & sides) & segment_turn_side_bit(side))) continue;
    int q = out.count++;
    for (; q > 0 && nearer_turn(f.best[side], out.turns[q - 1]); --q) out.turns[q] = out.turns[q - 1];
    out.turns[q] = f.best[side];
  }
  return out;
}

std::int64_t SegmentTurns::bucket_of(const Buckets& g, const RootSample& s, int dx, int dy, int dh) const {
  const double cell = params_.position_tolerance / g.split;
  const std::int64_t nh = g.heading_bins;
  const std::int64_t ix = static_cast<std::int64_t>(std::floor(s.x / cell)) + 2048 + dx;
  const std::int64_t iy = static_cast<std::int64_t>(std::floor(s.y / cell)) + 2048 + dy;
  const std::int64_t h = std::min<std::int64_t>(
      nh - 1, static_cast<std::int64_t>((wrap_angle(s.yaw) + kPi) / (2 * kPi) * static_cast<double>(nh)));
  return bucket_key(ix, iy, ((h + dh) % nh + nh) % nh);
}

int SegmentTurns::buckets_near(const Buckets& g, const RootSample& s, std::int64_t* keys) const {
  // Where s lies in its own cell and heading bin (fractions in [0, 1]).
  const double pt = params_.position_tolerance, ht = params_.heading_tolerance;
  const double cell = pt / g.split, bin = 2 * kPi / static_cast<double>(g.heading_bins);
  const double fx = s.x / cell - std::floor(s.x / cell), fy = s.y / cell - std::floor(s.y / cell);
  const double hv = (wrap_angle(s.yaw) + kPi) / (2 * kPi) * static_cast<double>(g.heading_bins);
  const double fh = std::clamp(hv - std::floor(hv), 0.0, 1.0);
  // A micrometre / microradian to spare: a target rounded into a skipped
  // bucket is still a tolerance away.
  const double reach = pt + 1e-6, reach_h = ht + 1e-6;
  const int offsets = 1 + 2 * g.split;  // kNear's first ones: 0, -1, 1 (, -2, 2)
  int n = 0;
  for (int a = 0; a < offsets; ++a) {
    const double gx = cell_gap(fx, kNear[a]) * cell;
    for (int b = 0; b < offsets; ++b) {
      const double gy = cell_gap(fy, kNear[b]) * cell;
      if (gx * gx + gy * gy >= reach * reach) continue;
      for (int c = 0; c < offsets; ++c)
        if (cell_gap(fh, kNear[c]) * bin < reach_h) keys[n++] = bucket_of(g, s, kNear[a], kNear[b], kNear[c]);
    }
  }
  return n;
}

int SegmentTurns::split_for(const Patch& p) const {
  // Targets per whole-tolerance bucket were they spread evenly over their
  // ground box and the circle: half buckets scan less when there are many,
  // and only cost look-ups and memory when there are few.
  constexpr double kSplitAbove = 64;
  const double pt = params_.position_tolerance;
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300, targets = 0;
  for (const Connection& cn : p.connections)
    for (std::int32_t j = 1; j + params_.min_tail < cn.sample_count; ++j) {
      const RootSample& s = p.samples[static_cast<size_t>(cn.first_sample + j)];
      x0 = std::min(x0, static_cast<double>(s.x));
      x1 = std::max(x1, static_cast<double>(s.x));
      y0 = std::min(y0, static_cast<double>(s.y));
      y1 = std::max(y1, static_cast<double>(s.y));
      targets += 1;
    }
  if (targets == 0) return 1;
  const double cells = ((x1 - x0) / pt + 1) * ((y1 - y0) / pt + 1) * std::floor(2 * kPi / params_.heading_tolerance);
  return targets / cells > kSplitAbove ? 2 : 1;
}

void SegmentTurns::bucket_patch(int patch) {
  // Targets: samples j of B with j >= 1 and min_tail samples after it (B
  // plays on), laid out bucket by bucket (buckets in key order), in
  // connection and sample order within a bucket: a counting sort, one hash
  // look-up per target.
  const Patch& p = lib_->patches[static_cast<size_t>(patch)];
  Buckets& b = buckets_[static_cast<size_t>(patch)];
  b.split = split_for(p);
  // Bins of at least 1 / split of the tolerance (heading_tolerance <= 1: at least 6 x split bins, so the
  // ones either side are distinct).
  b.heading_bins = std::max<std::int64_t>(
      1, static_cast<std::int64_t>(std::floor(2 * kPi * b.split / params_.heading_tolerance)));
  std::unordered_map<std::int64_t, std::int32_t> id_of;  // bucket key -> dense id
  std::vector<std::int64_t> key_of_id;
  std::vector<std::int32_t> id, count;                   // per target; per id
  id.reserve(p.samples.size());
  for (const Connection& cn : p.connections)
    for (std::int32_t j = 1; j + params_.min_tail < cn.sample_count; ++j) {
      const std::int64_t key = bucket_of(b, p.samples[static_cast<size_t>(cn.first_sample + j)], 0, 0, 0);
      const auto it = id_of.emplace(key, static_cast<std::int32_t>(key_of_id.size())).first;
      if (it->second == static_cast<std::int32_t>(key_of_id.size())) {
        key_of_id.push_back(key);
        count.push_back(0);
      }
      id.push_back(it->second);
      ++count[static_cast<size_t>(it->second)];
    }
  std::vector<std::int32_t> by_key(key_of_id.size());
  for (size_t k = 0; k < by_key.size(); ++k) by_key[k] = static_cast<std::int32_t>(k);
  std::sort(by_key.begin(), by_key.end(), [&](std::int32_t u, std::int32_t v) {
    return key_of_id[static_cast<size_t>(u)] < key_of_id[static_cast<size_t>(v)];
  });
  std::vector<std::int32_t> cursor(key_of_id.size());
  std::int32_t offset = 0;
  for (std::int32_t k : by_key) {
    const size_t ki = static_cast<size_t>(k);
    cursor[ki] = offset;
    b.range[key_of_id[ki]] = {offset, offset + count[ki]};
    offset += count[ki];
  }
  b.place.resize(id.size());
  b.target.resize(id.size());
  size_t t = 0;
  for (size_t c = 0; c < p.connections.size(); ++c) {
    const Connection& cn = p.connections[c];
    // What the search reads per target kept here, not looked up in the patch's samples (cache misses).
    const std::int32_t side = static_cast<std::int32_t>(p.exits[static_cast<size_t>(cn.exit)].side) & 3;
    for (std::int32_t j = 1; j + params_.min_tail < cn.sample_count; ++j) {
      const RootSample* s = &p.samples[static_cast<size_t>(cn.first_sample + j)];
      double vx, vy;
      ground_velocity(s, s + 1, vx, vy);
      const std::int32_t frame = s[1].frame == s->frame + 1 ? s->frame : -1;
      const size_t q = static_cast<size_t>(cursor[static_cast<size_t>(id[t++])]++);
      b.place[q] = Place{s->x, s->y, s->yaw, cn.exit * 4 + side};
      b.target[q] = Target{static_cast<float>(vx), static_cast<float>(vy), static_cast<std::int32_t>(c), j, frame};
    }
  }
}

void SegmentTurns::search(int patch, int conn, int i, bool keep_terms, int sides, Found& f) {
  const Patch& p = lib_->patches[static_cast<size_t>(patch)];
  const Buckets& bk = buckets_[static_cast<size_t>(patch)];
  const double pt = params_.position_tolerance, ht = params_.heading_tolerance, limit2 = params_.threshold * params_.threshold;
  const Connection& ca = p.connections[static_cast<size_t>(conn)];
  const RootSample* sa = &p.samples[static_cast<size_t>(ca.first_sample + i)];
  const int want = sides & ~f.searched & kAllTurnSides;
  f.searched = static_cast<std::uint8_t>(f.searched | want);
  float va[3];
  velocity_of(sa, va);
  std::vector<float> scratch_a, scratch_b;
  const FrameFeatures<float> fa = features(sa, va, scratch_a);
  const BoundQuery bq = keep_terms ? bound_query(fa) : BoundQuery{};
  const int n = static_cast<int>(joints_.size());
  const double nu = params_.velocity_weight, mu = params_.root_velocity_weight;
  // The nearest per side of the tile the turn leaves through (B's exit
  // side; on A's own side another exit than A's): a turn is for going
  // somewhere else, and the nearest poses all lead through A's side. Each
  // side's nearest depends on that side's targets only (its bound tightens
  // on its own best), so sides searched apart find what one search would.
  SegmentTurn* best = f.best;
  std::int64_t keys[kMaxBucketsNear];
  const int bucket_count = buckets_near(bk, *sa, keys);  // own bucket first: near poses tighten the bound early
  for (int kb = 0; kb < bucket_count; ++kb) {
    auto it = bk.range.find(keys[kb]);
    if (it == bk.range.end()) continue;
    for (std::int32_t q = it->second.first; q < it->second.second; ++q) {
      const Place& pl = bk.place[static_cast<size_t>(q)];
      const int side = pl.exit_side & 3;
      // The same way out (nothing to turn for), or a side not asked for.
      if ((pl.exit_side >> 2) == ca.exit || !(want & segment_turn_side_bit(side))) continue;
      const double ex = pl.x - sa->x, ey = pl.y - sa->y;
      if (ex * ex + ey * ey >= pt * pt || std::abs(wrap_angle(pl.yaw - sa->yaw)) >= ht) continue;
      const Target& tg = bk.target[static_cast<size_t>(q)];
      const std::int32_t b = tg.conn, j = tg.sample;
      const bool have = f.have & segment_turn_side_bit(side);
      double lim = limit2;
      if (have) {  // (the hair of slack keeps exact ties for `nearer_turn`)
        const double own = best[side].distance;
        lim = std::min(lim, own * own * (1 + 1e-6));
      }
      const float vb[3] = {tg.vx, tg.vy, 0.0f};
      double d2;
      if (keep_terms && tg.frame >= 0) {  // the common case: the bound, then this frame's kept terms
        if (bound_says_out(bq, tg.frame, root_velocity_term(fa.root_velocity, vb, mu), lim)) continue;
        d2 = kept_distance2(fa, tg.frame, vb, lim);
      } else {
        const RootSample* sb = &p.samples[static_cast<size_t>(p.connections[static_cast<size_t>(b)].first_sample + j)];
        d2 = frame_distance2(fa, features(sb, vb, scratch_b), weights_.data(), n, nu, mu, lim);
      }
      if (d2 >= lim || d2 >= limit2) continue;
      const SegmentTurn cand{i, b, j, static_cast<float>(std::sqrt(d2))};
      if (!have || nearer_turn(cand, best[side])) {
        best[side] = cand;
        f.have = static_cast<std::uint8_t>(f.have | segment_turn_side_bit(side));
      }
    }
  }
  forget_terms();
}

SegmentTurns::BoundQuery SegmentTurns::bound_query(const FrameFeatures<float>& fa) {
  if (++search_id_ == 0) {  // (after 2^32 searches: forget every frame's gap, start again)
    std::fill(gap_search_.begin(), gap_search_.end(), 0u);
    search_id_ = 1;
  }
  BoundQuery q{bound_.project(fa.rotations, fa.angular_velocities), 0.0};
  const double largest_rest = params_.threshold * params_.threshold * (1 + 2e-12);  // lim2 <= threshold^2
  q.pad = 2 * q.pa.slack * std::sqrt(largest_rest) + q.pa.slack * q.pa.slack;
  return q;
}

bool SegmentTurns::bound_says_out(const BoundQuery& q, std::int32_t f, double root_term, double lim2) {
  // D^2 = root_term + the joint terms, summed left to right: its rounding
  // stays within ~100 ulps of the sum, far inside the 1e-12 margin, so a
  // sample out by the bound is out by the exact distance too. The joint
  // terms are >= (sqrt(dd) kShrink - slack)^2, which is >= rest when
  // dd kShrink^2 >= rest + 2 slack sqrt(rest) + slack^2 (<= rest + pad).
  const double rest = lim2 + 1e-12 * (lim2 + root_term) - root_term;
  if (rest <= 0) return true;
  const size_t fi = static_cast<size_t>(f);
  if (gap_search_[fi] != search_id_) {
    gap_search_[fi] = search_id_;
    gap_[fi] = bound_.squared_gap(q.pa, f);
  }
  constexpr double kShrink2 = FrameDistanceBound::kShrink * FrameDistanceBound::kShrink;
  return static_cast<double>(gap_[fi]) * kShrink2 >= rest + q.pad;  // (NaN: false, the exact terms decide)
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

SegmentTurnList SegmentTurns::at_reference(int patch, int conn, int i, int sides) {
  if (!is_turn_point(patch, conn, i)) return {};
  Found f;
  search(patch, conn, i, false, kAllTurnSides, f);
  return list_of(f, sides);
}

}  // namespace mp
