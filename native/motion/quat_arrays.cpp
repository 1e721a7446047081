#include "motion/quat_arrays.h"

#include <vector>

#include "motion/quat.h"

namespace mp {
namespace {

using Mat3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;

Quat from_matrix(const double* m) {
  const Mat3 rotation = Eigen::Map<const Mat3>(m);
  Quat q(rotation);
  q.normalize();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  return q;
}

}  // namespace

void quat_multiply_n(const double* a, const double* b, double* out, std::int64_t n) {
  for (std::int64_t i = 0; i < n; ++i) store_quat(load_quat(a + 4 * i) * load_quat(b + 4 * i), out + 4 * i);
}

void quat_rotate_n(const double* q, const double* v, double* out, std::int64_t n) {
  for (std::int64_t i = 0; i < n; ++i) store_vec3(load_quat(q + 4 * i) * load_vec3(v + 3 * i), out + 3 * i);
}

void quat_to_matrix_n(const double* q, double* m, std::int64_t n) {
  for (std::int64_t i = 0; i < n; ++i) Eigen::Map<Mat3>(m + 9 * i) = load_quat(q + 4 * i).toRotationMatrix();
}

void quat_from_matrix_n(const double* m, double* q, std::int64_t n) {
  for (std::int64_t i = 0; i < n; ++i) store_quat(from_matrix(m + 9 * i), q + 4 * i);
}

void quat_make_continuous(double* q, std::int64_t steps, std::int64_t count) {
  for (std::int64_t s = 1; s < steps; ++s)
    for (std::int64_t c = 0; c < count; ++c) {
      double* cur = q + 4 * (s * count + c);
      const double* prev = cur - 4 * count;
      const double dot = cur[0] * prev[0] + cur[1] * prev[1] + cur[2] * prev[2] + cur[3] * prev[3];
      if (dot < 0.0)
        for (int k = 0; k < 4; ++k) cur[k] = -cur[k];
    }
}

void pose_rotations_n(const double* local, const double* rest, double* out, std::int64_t n, std::int64_t joints) {
  std::vector<Quat> r;
  r.reserve(static_cast<size_t>(joints));
  for (std::int64_t j = 0; j < joints; ++j) r.push_back(from_matrix(rest + 9 * j));
  for (std::int64_t i = 0; i < n; ++i)
    for (std::int64_t j = 0; j < joints; ++j) {
      const std::int64_t k = 4 * (i * joints + j);
      const Quat& rj = r[static_cast<size_t>(j)];
      store_quat(rj.conjugate() * load_quat(local + k) * rj, out + k);
    }
}

}  // namespace mp
