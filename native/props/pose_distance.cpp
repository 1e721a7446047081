#include "props/pose_distance.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "common/error.h"
#include "similarity/similarity.h"

namespace mp::props {

PoseDistance::PoseDistance(const LibraryMotion& m, const FramePositions& table, const std::vector<double>& weights,
                           ConnectParams::PoseMetric metric)
    : m_(&m), table_(&table), positions_(metric == ConnectParams::PoseMetric::Positions) {
  const Skeleton& sk = m.skeleton;
  const int J = sk.size();
  std::vector<double> w = weights.empty() ? default_joint_weights(sk) : weights;
  require(static_cast<int>(w.size()) == J, "connect: joint_weights has " + std::to_string(w.size()) +
                                               " values, the library skeleton " + std::to_string(J) + " joints");
  pelvis_ = sk.pelvis();
  for (int j = pelvis_; j >= 0; j = sk.joints[static_cast<size_t>(j)].parent) chain_.push_back(j);
  std::reverse(chain_.begin(), chain_.end());
  std::vector<bool> above(static_cast<size_t>(J), false);
  for (int j : chain_)
    if (j != pelvis_) above[static_cast<size_t>(j)] = true;
  double sum = 0;
  for (int j = 0; j < J; ++j) {
    const double v = w[static_cast<size_t>(j)];
    require(std::isfinite(v) && v >= 0, "connect: joint weights must be finite and >= 0");
    if (v > 0 && !above[static_cast<size_t>(j)]) {
      joints_.push_back(j);
      weights_.push_back(v);
      sum += v;
    }
  }
  require(sum > 0, "connect: at least one joint weight at or below the pelvis must be > 0");
  weight_sum_ = sum;
}

void PoseDistance::prepare(int target) {
  target_ = target;
  if (positions_) {
    const float* p = table_->frame(target);
    pt_.resize(static_cast<size_t>(table_->joints));
    for (size_t j = 0; j < pt_.size(); ++j) pt_[j] = Vec3(p[3 * j], p[3 * j + 1], p[3 * j + 2]);
  } else {
    rt_.resize(joints_.size());
    for (size_t k = 0; k < joints_.size(); ++k) rt_[k] = rotation(target, joints_[k]);
  }
}

// The sum runs in the same order with or without a limit, so a distance
// below the limit is to_target's bit for bit. The stop is taken only when
// the partial sum exceeds the limit's square by a relative 1e-9 (far above
// rounding), so a stopped frame's full distance is >= the limit too.
double PoseDistance::distance(int a, double limit) const {
  if (a == target_) return 0;
  const double scale = positions_ ? weight_sum_ : 1.0;  // d = sqrt(d2 / scale)
  const double stop2 = limit < 0 ? HUGE_VAL : limit * limit * scale * (1 + 1e-9);
  double d2 = 0;
  if (positions_) {
    const float* pa = table_->frame(a);
    for (size_t k = 0; k < joints_.size(); ++k) {
      const size_t j = static_cast<size_t>(joints_[k]);
      const Vec3 d(pa[3 * j] - pt_[j].x(), pa[3 * j + 1] - pt_[j].y(), pa[3 * j + 2] - pt_[j].z());
      d2 += weights_[k] * d.squaredNorm();
      if (d2 > stop2) return limit;
    }
    return std::sqrt(d2 / weight_sum_);
  }
  for (size_t k = 0; k < joints_.size(); ++k) {
    const Quat r = rotation(a, joints_[k]).conjugate() * rt_[k];
    const double angle = 2.0 * std::atan2(r.vec().norm(), std::abs(r.w()));
    d2 += weights_[k] * angle * angle;
    if (d2 > stop2) return limit;
  }
  return std::sqrt(d2);
}

Quat PoseDistance::local(int f, int j) const {
  const float* q = m_->rotations.data() +
                   (static_cast<size_t>(f) * static_cast<size_t>(m_->skeleton.size()) + static_cast<size_t>(j)) * 4;
  return Quat(q[0], q[1], q[2], q[3]).normalized();
}

// The pelvis' rotation in its ground frame (the heading twist removed);
// any other joint's local rotation.
Quat PoseDistance::rotation(int f, int j) const {
  if (j != pelvis_) return local(f, j);
  Quat r = Quat::Identity();
  for (int c : chain_) r = r * local(f, c);
  Quat t(r.w(), 0.0, 0.0, r.z());
  const double n = t.norm();
  t = n > 1e-12 ? Quat(t.w() / n, 0.0, 0.0, t.z() / n) : Quat::Identity();
  return (t.conjugate() * r).normalized();
}

}  // namespace mp::props
