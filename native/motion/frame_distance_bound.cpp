// The frame distance's lower bound (frame_distance_bound.h): the embedding,
// its principal axes and the projected rows.
#include "motion/frame_distance_bound.h"

#include <Eigen/Eigenvalues>
#include <algorithm>

namespace mp {

namespace {

constexpr int kSampleFrames = 2048;  // frames the principal axes are estimated from (any axes keep the bound)
constexpr double kWithin90Degrees = 0.70711;  // |dot| with the mean above cos(45 deg): rotations within 90 deg of it

double norm4(const float* q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return std::sqrt(w * w + x * x + y * y + z * z);
}

double dot4(const float* q, const double* m) { return q[0] * m[0] + q[1] * m[1] + q[2] * m[2] + q[3] * m[3]; }

}  // namespace

FrameDistanceBound::FrameDistanceBound(const std::vector<float>& rotations, const std::vector<float>& rates, int joints,
                                       const std::vector<double>& weights, double nu)
    : joints_(joints) {
  const size_t n = static_cast<size_t>(joints), F = n == 0 ? 0 : rotations.size() / (4 * n), dims = 7 * n;
  scale_q_.assign(n, 0.0);
  scale_v_.assign(n, 0.0);
  mean_q_.assign(4 * n, 0.0);
  sign_free_.assign(n, 0);
  for (size_t k = 0; k < n; ++k) {
    scale_v_[k] = std::sqrt(weights[k]) * nu;
    // The signs' reference: the rotations summed with signs towards frame 0's.
    double m[4] = {0, 0, 0, 0};
    bool unit = true;  // a joint with a (near) zero quaternion has no chord bound: left out
    for (size_t f = 0; f < F; ++f) {
      const float* q = &rotations[(f * n + k) * 4];
      const double len = norm4(q);
      unit = unit && len > 0.5 && std::isfinite(len);
      const double s = (dot4(q, mean_q_.data() + 4 * k) < 0 && f > 0) ? -1.0 : 1.0;
      if (f == 0) std::copy(q, q + 4, mean_q_.begin() + static_cast<std::ptrdiff_t>(4 * k));
      for (int c = 0; c < 4; ++c) m[c] += s * q[c] / len;
    }
    if (!unit || F == 0) continue;
    const double ml = std::sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2] + m[3] * m[3]);
    for (int c = 0; c < 4; ++c) mean_q_[4 * k + static_cast<size_t>(c)] = ml > 0 ? m[c] / ml : (c == 0 ? 1.0 : 0.0);
    bool near = true;
    for (size_t f = 0; f < F && near; ++f) {
      const float* q = &rotations[(f * n + k) * 4];
      near = std::abs(dot4(q, mean_q_.data() + 4 * k)) / norm4(q) > kWithin90Degrees;
    }
    sign_free_[k] = near ? 0 : 1;
    scale_q_[k] = 2 * std::sqrt(weights[k]);
  }
  // Principal axes from a sample of the frames.
  const size_t step = std::max<size_t>(1, F / kSampleFrames);
  std::vector<double> x(dims);
  Eigen::VectorXd centre = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(dims));
  std::vector<size_t> sample;
  for (size_t f = 0; f < F; f += step) sample.push_back(f);
  Eigen::MatrixXd c(static_cast<Eigen::Index>(dims), static_cast<Eigen::Index>(sample.size()));
  for (size_t i = 0; i < sample.size(); ++i) {
    embed(&rotations[sample[i] * n * 4], &rates[sample[i] * n * 3], x.data());
    c.col(static_cast<Eigen::Index>(i)) = Eigen::Map<const Eigen::VectorXd>(x.data(), static_cast<Eigen::Index>(dims));
  }
  if (!sample.empty()) centre = c.rowwise().mean();
  center_.assign(centre.data(), centre.data() + dims);
  axes_.assign(static_cast<size_t>(kAxes) * dims, 0.0);
  if (!sample.empty() && dims > 0) {
    c.colwise() -= centre;
    const Eigen::MatrixXd cov = c * c.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(cov);
    const size_t kept = std::min<size_t>(kAxes, dims);
    for (size_t a = 0; a < kept; ++a)  // largest variance first (eigenvalues ascend)
      for (size_t d = 0; d < dims; ++d)
        axes_[a * dims + d] = eig.eigenvectors()(static_cast<Eigen::Index>(d), static_cast<Eigen::Index>(dims - 1 - a));
  }
  rows_.assign(F * kAxes, 0.0f);
  for (size_t f = 0; f < F; ++f) {
    const Projected p = project(&rotations[f * n * 4], &rates[f * n * 3]);
    std::copy(p.axis, p.axis + kAxes, &rows_[f * kAxes]);
    double len2 = 0;
    for (float v : p.axis) len2 += static_cast<double>(v) * v;
    max_norm_ = std::max(max_norm_, std::sqrt(len2));
  }
}

void FrameDistanceBound::embed_joint(size_t k, const float* q, const float* rate, double* out) const {
  const double len = norm4(q);
  if (scale_q_[k] == 0 || !(len > 0)) {
    std::fill(out, out + 4, 0.0);
  } else if (sign_free_[k]) {
    for (int c = 0; c < 4; ++c) out[c] = scale_q_[k] * std::abs(q[c] / len);
  } else {
    const double s = dot4(q, mean_q_.data() + 4 * k) < 0 ? -scale_q_[k] : scale_q_[k];
    for (int c = 0; c < 4; ++c) out[c] = s * (q[c] / len);
  }
  for (int c = 0; c < 3; ++c) out[4 + c] = scale_v_[k] * rate[c];
}

void FrameDistanceBound::embed(const float* rotations, const float* rates, double* x) const {
  for (size_t k = 0; k < static_cast<size_t>(joints_); ++k) embed_joint(k, rotations + 4 * k, rates + 3 * k, x + 7 * k);
}

FrameDistanceBound::Projected FrameDistanceBound::project(const float* rotations, const float* rates) const {
  const size_t dims = 7 * static_cast<size_t>(joints_);
  double v[kAxes] = {};
  for (size_t k = 0; k < static_cast<size_t>(joints_); ++k) {  // joint by joint: no buffer of the whole embedding
    double x[7];
    embed_joint(k, rotations + 4 * k, rates + 3 * k, x);
    for (size_t a = 0; a < kAxes; ++a)
      for (size_t d = 0; d < 7; ++d) v[a] += axes_[a * dims + 7 * k + d] * (x[d] - center_[7 * k + d]);
  }
  Projected p{};
  double len2 = 0;
  for (size_t a = 0; a < kAxes; ++a) {
    p.axis[a] = static_cast<float>(v[a]);
    len2 += v[a] * v[a];
  }
  // Float rows: each component within 2^-24 of itself, so a pair's
  // difference within 2^-24 (|a| + |b|); 1e-6 covers it and the axes'
  // departure from orthonormal (~1e-14) with room.
  p.slack = 1e-6 * (std::sqrt(len2) + std::max(max_norm_, std::sqrt(len2))) + 1e-9;
  return p;
}

}  // namespace mp
