#pragma once
// Quaternions of Euler channels (BVH rotation channels, read left to right:
// R(axis0, a0) R(axis1, a1) R(axis2, a2)), fast: the sines and cosines of
// the half angles come from one branch-free loop over all angles of a frame
// (the compiler vectorises it), not from one libm call per angle, which was
// a quarter of the BVH reader's time.
//
// half_angle_sin_cos is within ~1 ulp of the exact values (fdlibm's kernel
// polynomials after a three-part reduction by pi/2), so the quaternions
// differ from libm's at rounding level only; the BVH reader, the library's
// pose playback (library/library_database.cpp) and the tests all use these
// functions, so they agree bit for bit with each other.
#include <cmath>
#include <cstdint>

#include "motion/quat.h"

namespace mp {
namespace euler_quat_detail {

// Above this |x| (radians) the reduction's three-part pi/2 loses accuracy:
// such angles (more than ~3 million degrees) go to libm.
inline constexpr double kReducedRange = 1.0e5;

// sin and cos of x for |x| <= kReducedRange, no branches.
inline void reduced_sin_cos(double x, double& s, double& c) {
  constexpr double kTwoOverPi = 6.36619772367581382433e-01;
  constexpr double kShifter = 6755399441055744.0;  // 1.5 * 2^52: adding it rounds to an integer
  // pi/2 = kPio2a + kPio2b + kPio2c; a and b have 33 significant bits, so
  // n * a and n * b are exact for |n| < 2^20 (fdlibm's pio2_1, pio2_2, pio2_2t).
  constexpr double kPio2a = 1.57079632673412561417e+00;
  constexpr double kPio2b = 6.07710050630396597660e-11;
  constexpr double kPio2c = 2.02226624879595063154e-21;
  const double n = (x * kTwoOverPi + kShifter) - kShifter;    // x / (pi/2), rounded
  const double q = n - 4.0 * ((n * 0.25 + kShifter) - kShifter);  // quadrant, n mod 4 in -2 .. 2
  const double r = ((x - n * kPio2a) - n * kPio2b) - n * kPio2c;  // |r| <= pi/4 (+ rounding)
  const double z = r * r;
  // fdlibm __kernel_sin and __kernel_cos (|r| <= pi/4, error < 1 ulp).
  const double sr = r + z * r * (-1.66666666666666324348e-01 +
                                 z * (8.33333333332248946124e-03 +
                                      z * (-1.98412698298579493134e-04 +
                                           z * (2.75573137070700676789e-06 +
                                                z * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)))));
  const double p = z * (4.16666666666666019037e-02 +
                        z * (-1.38888888888741095749e-03 +
                             z * (2.48015872894767294178e-05 +
                                  z * (-2.75573143513906633035e-07 +
                                       z * (2.08757232129817482790e-09 + z * -1.13596475577881948265e-11)))));
  const double hz = 0.5 * z, w = 1.0 - hz;
  const double cr = w + (((1.0 - w) - hz) + z * p);
  // Quadrant q (mod 4): sin x = (s, c, -s, -c)[q], cos x = (c, -s, -c, s)[q].
  // Selects on doubles only, so the loop of half_angle_sin_cos vectorises.
  const bool odd = std::fabs(q) == 1.0, half_turn = std::fabs(q) == 2.0;
  const double sin_abs = odd ? cr : sr, cos_abs = odd ? sr : cr;
  s = half_turn || q == -1.0 ? -sin_abs : sin_abs;
  c = half_turn || q == 1.0 ? -cos_abs : cos_abs;
}

}  // namespace euler_quat_detail

// s[i] = sin(angles[i] / 2), c[i] = cos(angles[i] / 2) (radians) for i < n.
inline void half_angle_sin_cos(const double* angles, std::int64_t n, double* s, double* c) {
  using namespace euler_quat_detail;
  for (std::int64_t i = 0; i < n; ++i) reduced_sin_cos(0.5 * angles[i], s[i], c[i]);
  for (std::int64_t i = 0; i < n; ++i) {  // (a separate pass keeps the loop above branch-free)
    const double half = 0.5 * angles[i];
    if (!(std::fabs(half) <= kReducedRange)) {
      s[i] = std::sin(half);
      c[i] = std::cos(half);
    }
  }
}

// R(axes[0], a0) ... R(axes[count - 1], a[count - 1]), normalised, into
// wxyz (w, x, y, z), from the half-angle sines s and cosines c (count 0..3;
// 0 gives the identity). Plain scalar products, no branch on the axes.
inline void euler_quat(const int* axes, const double* s, const double* c, int count, double* wxyz) {
  double w = 1.0, x = 0.0, y = 0.0, z = 0.0;
  for (int r = 0; r < count; ++r) {  // q = q * (c, s * unit(axis))
    const double bw = c[r], bx = axes[r] == 0 ? s[r] : 0.0, by = axes[r] == 1 ? s[r] : 0.0,
                 bz = axes[r] == 2 ? s[r] : 0.0;
    const double nw = w * bw - x * bx - y * by - z * bz;
    const double nx = w * bx + x * bw + y * bz - z * by;
    const double ny = w * by - x * bz + y * bw + z * bx;
    const double nz = w * bz + x * by - y * bx + z * bw;
    w = nw;
    x = nx;
    y = ny;
    z = nz;
  }
  const double inv = 1.0 / std::sqrt(w * w + x * x + y * y + z * z);
  wxyz[0] = w * inv;
  wxyz[1] = x * inv;
  wxyz[2] = y * inv;
  wxyz[3] = z * inv;
}

// The same from the angles (radians; count 0..3).
inline Quat euler_quat(const int* axes, const double* angles, int count) {
  double s[3], c[3], wxyz[4];
  half_angle_sin_cos(angles, count, s, c);
  euler_quat(axes, s, c, count, wxyz);
  return load_quat(wxyz);
}

}  // namespace mp
