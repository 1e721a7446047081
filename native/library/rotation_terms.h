#pragma once
// Rotation matrices from a library's float (w, x, y, z) quaternions, in
// double, written term by term (and multiplied in the order) the NumPy code
// they replaced used, so merged libraries and a library's Database stay
// byte-identical to what that code made (library_merge.cpp,
// library_database.cpp). Everything else uses motion/quat.h.
#include <array>

namespace mp::rotation_terms {

using Mat3 = std::array<std::array<double, 3>, 3>;

inline Mat3 quat_matrix(const float* q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return {{{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
           {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
           {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}}};
}

// a b, each entry summed over k = 0, 1, 2 from 0.
inline Mat3 times(const Mat3& a, const Mat3& b) {
  Mat3 out{};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      double s = 0.0;
      for (int k = 0; k < 3; ++k) s += a[r][k] * b[k][c];
      out[r][c] = s;
    }
  return out;
}

}  // namespace mp::rotation_terms
