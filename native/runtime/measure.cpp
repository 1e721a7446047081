#include "runtime/measure.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"

namespace mp {

using rt::V3;
using rt::Q4;

void Histogram::add(double v) {
  if (!(v >= 0)) v = 0;
  const double b = v / bin;
  const size_t i = b >= static_cast<double>(counts.size() - 1) ? counts.size() - 1 : static_cast<size_t>(b);
  ++counts[i];
  ++total;
  sum_nano += static_cast<std::int64_t>(std::llround(v * 1e9));
  max = std::max(max, v);
}

void Histogram::merge(const Histogram& o) {
  for (size_t i = 0; i < counts.size() && i < o.counts.size(); ++i) counts[i] += o.counts[i];
  total += o.total;
  sum_nano += o.sum_nano;
  max = std::max(max, o.max);
}

double Histogram::percentile(double q) const {
  if (total == 0) return 0;
  const double target = q * static_cast<double>(total);
  std::int64_t run = 0;
  for (size_t i = 0; i < counts.size(); ++i) {
    run += counts[i];
    if (static_cast<double>(run) >= target && counts[i] > 0) return std::min(max, (static_cast<double>(i) + 1) * bin);
  }
  return max;
}

void MotionStats::merge(const MotionStats& o) {
  step.merge(o.step);
  accel.merge(o.accel);
  slide.merge(o.slide);
  contact_frames += o.contact_frames;
  frames += o.frames;
}

void world_positions(const MeasureSetup& m, V3 root_pos, const float* rotations, V3* out, Q4* world) {
  const int J = static_cast<int>(m.parents.size());
  world[0] = rt::load_q(rotations);
  out[0] = root_pos;
  for (int j = 1; j < J; ++j) {
    const int p = m.parents[static_cast<size_t>(j)];
    world[static_cast<size_t>(j)] = rt::mul(world[static_cast<size_t>(p)], rt::load_q(rotations + 4 * j));
    out[j] = out[p] + rt::rotate(world[static_cast<size_t>(p)], m.offsets[static_cast<size_t>(j)]);
  }
}

MeasureSetup make_measure_setup(const LibraryMotion& motion, const MeasureParams& params) {
  require(params.contact_height > 0 && params.contact_speed > 0, "contact_height and contact_speed must be positive");
  MeasureSetup m;
  m.fps = motion.fps;
  m.params = params;
  const Skeleton& sk = motion.skeleton;
  const int J = sk.size();
  m.parents = sk.parents();
  m.pelvis = sk.pelvis();
  {
    std::vector<std::uint8_t> in(static_cast<size_t>(J), 0);
    for (int j = 0; j < J; ++j) {
      in[static_cast<size_t>(j)] = j == m.pelvis || (m.parents[static_cast<size_t>(j)] >= 0 && in[static_cast<size_t>(m.parents[static_cast<size_t>(j)])]);
      if (in[static_cast<size_t>(j)]) m.body.push_back(j);
    }
  }
  for (const Joint& j : sk.joints)
    m.offsets.push_back({static_cast<float>(j.offset.x()), static_cast<float>(j.offset.y()), static_cast<float>(j.offset.z())});
  const int F = motion.frame_count();
  if (J == 0 || F == 0) return m;
  // Heights over (a sample of) the library frames, in the pelvis ground frame.
  const int stride = std::max(1, F / 2000);
  std::vector<std::vector<float>> heights(static_cast<size_t>(J));
  std::vector<V3> pos(static_cast<size_t>(J));
  std::vector<Q4> scratch(static_cast<size_t>(J));
  for (int f = 0; f < F; f += stride) {
    const float* ro = &motion.root_offsets[static_cast<size_t>(f) * 3];
    world_positions(m, rt::load_v(ro), &motion.rotations[static_cast<size_t>(f) * J * 4], pos.data(), scratch.data());
    for (int j = 0; j < J; ++j) heights[static_cast<size_t>(j)].push_back(pos[static_cast<size_t>(j)].z);
  }
  std::vector<float> median(static_cast<size_t>(J)), low(static_cast<size_t>(J));
  float tallest = 0;
  for (int j = 0; j < J; ++j) {
    auto& h = heights[static_cast<size_t>(j)];
    std::sort(h.begin(), h.end());
    median[static_cast<size_t>(j)] = h[h.size() / 2];
    low[static_cast<size_t>(j)] = h[h.size() / 20];
    tallest = std::max(tallest, median[static_cast<size_t>(j)]);
  }
  const auto children = sk.children();
  for (int j = 1; j < J; ++j)
    if (children[static_cast<size_t>(j)].empty() && median[static_cast<size_t>(j)] < 0.2f * tallest) m.feet.push_back(j);
  if (m.feet.empty()) {
    std::vector<int> order;
    for (int j = 1; j < J; ++j) order.push_back(j);
    std::sort(order.begin(), order.end(), [&](int a, int b) { return median[static_cast<size_t>(a)] < median[static_cast<size_t>(b)]; });
    for (size_t i = 0; i < order.size() && i < 2; ++i) m.feet.push_back(order[i]);
  }
  for (int j : m.feet) m.foot_floor.push_back(low[static_cast<size_t>(j)]);
  return m;
}

void Meter::push(const V3* p, bool junction, bool junctions_only, MotionStats& s, MotionStats* also, MotionStats* also2) {
  MotionStats* const dst[3] = {&s, also, also2};
  auto each = [&](auto&& fn) {
    for (MotionStats* d : dst)
      if (d) fn(*d);
  };
  each([](MotionStats& d) { ++d.frames; });
  const size_t J = m_->parents.size();
  if (p1_.size() != J) {
    p1_.resize(J);
    p2_.resize(J);
  }
  if (pending_ && have_ >= 2) {
    double a = 0;
    for (int j : m_->body) a = std::max(a, static_cast<double>(rt::length(p[j] - p1_[static_cast<size_t>(j)] * 2.0f + p2_[static_cast<size_t>(j)])));
    each([&](MotionStats& d) { d.accel.add(std::max(a, pending_accel_)); });
  }
  pending_ = false;
  const bool record = junctions_only ? junction : !junction;
  if (have_ >= 1 && record) {
    double d = 0;
    const size_t k = static_cast<size_t>(m_->pelvis);
    for (int j : m_->body)
      d = std::max(d, static_cast<double>(rt::length((p[j] - p[k]) - (p1_[static_cast<size_t>(j)] - p1_[k]))));
    each([&](MotionStats& o) { o.step.add(d); });
    if (have_ >= 2) {
      double a = 0;
      for (int j : m_->body) a = std::max(a, static_cast<double>(rt::length(p[j] - p1_[static_cast<size_t>(j)] * 2.0f + p2_[static_cast<size_t>(j)])));
      if (junctions_only) {
        pending_ = true;
        pending_accel_ = a;
      } else {
        each([&](MotionStats& o) { o.accel.add(a); });
      }
    }
  }
  if (have_ >= 1) {
    for (size_t f = 0; f < m_->feet.size(); ++f) {
      const int j = m_->feet[f];
      const V3 d = p[j] - p1_[static_cast<size_t>(j)];
      const double speed = std::sqrt(static_cast<double>(d.x * d.x + d.y * d.y)) * m_->fps;
      if (p[j].z < m_->foot_floor[f] + m_->params.contact_height && speed < m_->params.contact_speed)
        each([&](MotionStats& o) {
          o.slide.add(speed);
          ++o.contact_frames;
        });
    }
  }
  std::swap(p2_, p1_);
  std::copy(p, p + J, p1_.begin());
  ++have_;
}

MotionStats measure_source(const Library& lib, const MeasureSetup& m, int max_connections) {
  std::vector<int> all(lib.patches.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  return measure_source(lib, m, all, max_connections);
}

MotionStats measure_source(const Library& lib, const MeasureSetup& m, const std::vector<int>& patches,
                           int max_connections) {
  MotionStats s;
  const LibraryMotion& mo = lib.motion;
  const int J = mo.skeleton.size();
  if (J == 0) return s;
  for (int i : patches)
    require(i >= 0 && static_cast<size_t>(i) < lib.patches.size(), "measure_source: patch index out of range");
  int total = 0;
  for (int i : patches) total += static_cast<int>(lib.patches[static_cast<size_t>(i)].connections.size());
  const int stride = std::max(1, total / std::max(1, max_connections));
  Meter meter(&m);
  std::vector<V3> pos(static_cast<size_t>(J));
  std::vector<float> rot(static_cast<size_t>(J) * 4);
  std::vector<Q4> scratch(static_cast<size_t>(J));
  int seen = 0;
  for (int pi : patches) {
    const Patch& p = lib.patches[static_cast<size_t>(pi)];
    for (const Connection& cn : p.connections) {
      if (seen++ % stride) continue;
      meter.reset();
      int prev = -2;
      for (int i = 0; i < cn.sample_count; ++i) {
        const RootSample& rs = p.samples[static_cast<size_t>(cn.first_sample + i)];
        const size_t f = static_cast<size_t>(rs.frame);
        const Q4 yaw = rt::yaw_q(rs.yaw);
        std::copy(&mo.rotations[f * J * 4], &mo.rotations[(f + 1) * J * 4], rot.begin());
        rt::store_q(rt::mul(yaw, rt::load_q(&rot[0])), &rot[0]);
        const V3 root = V3{rs.x, rs.y, 0} + rt::rotate(yaw, rt::load_v(&mo.root_offsets[f * 3]));
        world_positions(m, root, rot.data(), pos.data(), scratch.data());
        if (rs.frame != prev + 1) meter.reset();
        meter.push(pos.data(), false, false, s);
        prev = rs.frame;
      }
    }
  }
  return s;
}

JoinedSource joined_source(const MotionStats& a, const MotionStats& b) {
  return {std::max(a.step.percentile(0.999), b.step.percentile(0.999)),
          std::max(a.accel.percentile(0.999), b.accel.percentile(0.999))};
}

}  // namespace mp
