#include "similarity/bound_embedding.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>

#include "common/parallel.h"

namespace mp {

namespace {

// Rows used to estimate means and principal axes (any rows keep exactness;
// more only sharpen the bound).
constexpr int kSampleRows = 4096;

std::vector<int> sample_rows(int frames) {
  std::vector<int> rows;
  const int step = std::max(1, frames / kSampleRows);
  for (int f = 0; f < frames; f += step) rows.push_back(f);
  return rows;
}

// The average rotation of one joint (principal eigenvector of sum q q^T,
// which ignores quaternion signs).
Eigen::Vector4d mean_rotation(const PoseFeatures& pf, int k, const std::vector<int>& rows) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  for (int f : rows) {
    const Eigen::Map<const Eigen::Vector4d> q(pf.rotation(f) + 4 * k);
    m += q * q.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(m);
  return eig.eigenvectors().col(3);
}

void parallel_for(int threads, int n, const std::function<void(int, int)>& body) {
  threads = std::max(1, std::min(threads, n / 1024 + 1));
  if (threads == 1) return body(0, n);
  const int chunk = (n + threads - 1) / threads;
  parallel_tasks(threads, threads, [&](int t, int) { body(t * chunk, std::min(n, (t + 1) * chunk)); });
}

// Per joint: mean rotation and whether every frame is within 90 degrees of it.
// Returns how many joints are not (they use absolute values).
int joint_means(const PoseFeatures& pf, const std::vector<int>& rows, std::vector<Eigen::Vector4d>& mean,
                std::vector<bool>& fixed_sign) {
  const int F = pf.frames, K = pf.joint_count();
  mean.resize(K);
  fixed_sign.assign(K, true);
  int using_abs = 0;
  for (int k = 0; k < K; ++k) {
    mean[k] = mean_rotation(pf, k, rows);
    for (int f = 0; f < F && fixed_sign[k]; ++f) {
      const Eigen::Map<const Eigen::Vector4d> q(pf.rotation(f) + 4 * k);
      // |dot| >= cos(45 deg) with a safety margin for rounding.
      if (std::abs(q.dot(mean[k])) < std::sqrt(0.5) + 1e-9) fixed_sign[k] = false;
    }
    if (!fixed_sign[k]) ++using_abs;
  }
  return using_abs;
}

// X: the unsorted embedding, frames x (7 K + 3).
std::vector<double> embed_frames(const PoseFeatures& pf, const std::vector<Eigen::Vector4d>& mean,
                                 const std::vector<bool>& fixed_sign, int threads) {
  const int F = pf.frames, K = pf.joint_count();
  const int E = 7 * K + 3;
  std::vector<double> x(static_cast<size_t>(F) * E);
  const double nu = pf.velocity_weight, mu = pf.root_velocity_weight;
  parallel_for(threads, F, [&](int begin, int end) {
    for (int f = begin; f < end; ++f) {
      double* row = x.data() + static_cast<size_t>(f) * E;
      for (int k = 0; k < K; ++k) {
        const double s = 2.0 * std::sqrt(pf.weights[k]);
        const double* q = pf.rotation(f) + 4 * k;
        const Eigen::Vector4d& m = mean[k];
        if (fixed_sign[k]) {
          const double sign = (q[0] * m[0] + q[1] * m[1] + q[2] * m[2] + q[3] * m[3]) < 0 ? -s : s;
          for (int c = 0; c < 4; ++c) row[4 * k + c] = sign * q[c];
        } else {
          // conj(mean) * q, then absolute values.
          const Quat r = Quat(m[0], m[1], m[2], m[3]).conjugate() * Quat(q[0], q[1], q[2], q[3]);
          row[4 * k + 0] = s * std::abs(r.w());
          row[4 * k + 1] = s * std::abs(r.x());
          row[4 * k + 2] = s * std::abs(r.y());
          row[4 * k + 3] = s * std::abs(r.z());
        }
        const double v = nu * std::sqrt(pf.weights[k]);
        const double* w = pf.angular_velocity(f) + 3 * k;
        for (int c = 0; c < 3; ++c) row[4 * K + 3 * k + c] = v * w[c];
      }
      const double* rv = pf.root_velocity(f);
      for (int c = 0; c < 3; ++c) row[7 * K + c] = mu * rv[c];
    }
  });
  return x;
}

// Principal axes of the sample rows of x (E columns): their centre and the
// kProjected orthonormal axes of largest variance, largest first.
void principal_axes(const std::vector<double>& x, int E, const std::vector<int>& rows, Eigen::VectorXd& centre,
                    Eigen::MatrixXd& axes) {
  centre = Eigen::VectorXd::Zero(E);
  for (int f : rows) centre += Eigen::Map<const Eigen::VectorXd>(x.data() + static_cast<size_t>(f) * E, E);
  centre /= static_cast<double>(rows.size());
  Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(E, E);
  {
    Eigen::MatrixXd c(E, static_cast<Eigen::Index>(rows.size()));
    for (size_t i = 0; i < rows.size(); ++i)
      c.col(static_cast<Eigen::Index>(i)) = Eigen::Map<const Eigen::VectorXd>(x.data() + static_cast<size_t>(rows[i]) * E, E) - centre;
    cov.selfadjointView<Eigen::Lower>().rankUpdate(c);
    cov = cov.selfadjointView<Eigen::Lower>();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(cov);
  const int M = BoundEmbedding::kProjected;
  const int kept = std::min(M, E);
  // Orthonormal columns, largest variance first (eigenvalues ascend).
  axes = Eigen::MatrixXd::Zero(E, M);
  for (int d = 0; d < kept; ++d) axes.col(d) = eig.eigenvectors().col(E - 1 - d);
}

// Rows in the order of a k-d tree over their projections (float, so the
// tree's boxes bound the float pair bounds); projections (by axis) and
// embedding rows stored in that order.
void tree_and_store(const std::vector<double>& x, const std::vector<double>& proj, int threads, BoundEmbedding& out) {
  const int F = out.frames, E = out.dims, M = BoundEmbedding::kProjected;
  {
    std::vector<float> points(proj.size());
    std::transform(proj.begin(), proj.end(), points.begin(), [](double v) { return static_cast<float>(v); });
    out.tree = build_frame_tree(points, F, M, BoundEmbedding::kLeafRows);
  }
  out.order = out.tree.order;
  out.projected.resize(proj.size());
  out.embedded.resize(x.size());
  double largest = 0;
  for (double v : proj) largest = std::max(largest, std::abs(v));
  // Each stored coordinate is off by <= u |p| and each float difference by
  // another u |diff| (u = 2^-24), so a difference vector of M axes is off by
  // at most 4 u max|p| sqrt(M); doubled for the float sums of squares.
  out.float_error = 8.0 * std::ldexp(1.0, -24) * largest * std::sqrt(static_cast<double>(M)) + 1e-30;
  parallel_for(threads, F, [&](int begin, int end) {
    for (int i = begin; i < end; ++i) {
      const int f = out.order[i];
      for (int d = 0; d < M; ++d)
        out.projected[static_cast<size_t>(d) * F + i] = static_cast<float>(proj[static_cast<size_t>(f) * M + d]);
      std::copy_n(x.data() + static_cast<size_t>(f) * E, E, out.embedded.data() + static_cast<size_t>(i) * E);
    }
  });
}

}  // namespace

BoundEmbedding build_bound_embedding(const PoseFeatures& pf, int threads) {
  BoundEmbedding out;
  const int F = pf.frames, K = pf.joint_count();
  const int E = 7 * K + 3;
  out.frames = F;
  out.dims = E;
  const std::vector<int> rows = sample_rows(F);
  std::vector<Eigen::Vector4d> mean;
  std::vector<bool> fixed_sign;
  out.joints_using_abs = joint_means(pf, rows, mean, fixed_sign);
  const std::vector<double> x = embed_frames(pf, mean, fixed_sign, threads);
  Eigen::VectorXd centre;
  Eigen::MatrixXd axes;
  principal_axes(x, E, rows, centre, axes);
  const int M = BoundEmbedding::kProjected;
  std::vector<double> proj(static_cast<size_t>(F) * M);
  parallel_for(threads, F, [&](int begin, int end) {
    for (int f = begin; f < end; ++f) {
      const Eigen::VectorXd v = Eigen::Map<const Eigen::VectorXd>(x.data() + static_cast<size_t>(f) * E, E) - centre;
      Eigen::Map<Eigen::VectorXd>(proj.data() + static_cast<size_t>(f) * M, M) = axes.transpose() * v;
    }
  });
  tree_and_store(x, proj, threads, out);
  return out;
}

}  // namespace mp
