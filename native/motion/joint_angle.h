#pragma once
// The per-joint angle of the frame distance (motion/frame_distance.h),
// shared by the scalar distance (frame_distance2: the similarity search's
// brute-force reference and the runtime's turns inside a segment) and the
// batched one (similarity/distance_batch.h): one template, instantiated for
// double and for a SIMD vector of doubles, so both evaluate the same
// operations in the same order and round alike, lane for lane.
//
// Floating-point contraction (a * b + c fused into one rounding) would let
// the compiler round the two differently on machines with FMA. Clang turns
// it off for the file; GCC contracts only when FMA is in the instruction set,
// which x86-64 builds never enable here (the AVX2 clone of the batch leaves
// FMA out), so only other GCC targets need the (inlining-hostile) pragma.
#if defined(__clang__)
#pragma clang fp contract(off)
#elif defined(__GNUC__) && !defined(__x86_64__) && !defined(__i386__)
#pragma GCC optimize("fp-contract=off")
#endif

#include <cmath>

namespace mp::joint_angle {

constexpr double kPi2 = 1.57079632679489661923, kPi4 = 0.78539816339744830962;
constexpr double kMoreBits = 6.123233995736765886130e-17;  // pi/2 - double(pi/2)
constexpr double kReduceAbove = 0.66;                         // x above this: atan(x) = pi/4 + atan((x-1)/(x+1))

// T is double or a GCC/Clang vector of doubles; `splat` makes a T of a constant.
template <typename T>
inline T splat(double v) {
  return T{} + v;
}
template <>
inline double splat<double>(double v) {
  return v;
}

// The Cephes atan rational approximation on [0, 0.66] (~1 ulp).
template <typename T>
inline T atan_numerator(T z) {
  return ((((-8.750608600031904122785e-1 * z - 1.615753718733365076637e1) * z - 7.500855792314704667340e1) * z -
           1.228866684490136173410e2) * z - 6.485021904942025371773e1);
}
template <typename T>
inline T atan_denominator(T z) {
  return (((((z + 2.485846490142306297962e1) * z + 1.650270098316988542046e2) * z + 4.328810604912902668951e2) * z +
           4.853903996359136964868e2) * z + 1.945506571482613964425e2);
}

// The quotient min(sv, cw) / max(sv, cw) in [0, 1] (the same value as the
// textbook c / s when s > c, else s / c; 0 when both are 0) for
// twice_atan2. sv, cw >= 0, the square root already taken by the caller
// (std::sqrt or a vector square root: both exact IEEE operations).
template <typename T>
inline T atan_quotient(T sv, T cw) {
  const auto swapped = sv > cw;
  const auto both_zero = (sv == 0.0) & (cw == 0.0);
  const T lo = swapped ? cw : sv, hi = swapped ? sv : cw;
  return lo / (both_zero ? splat<T>(1.0) : hi);
}

// 2 atan2(sv, cw) (0 when both are 0) from x = atan_quotient(sv, cw),
// branch-free. kMayReduce = false drops the range reduction (and its
// division) when the caller knows no x is above kReduceAbove: the same
// value then, since the reduction's base and extra are 0 there.
template <bool kMayReduce = true, typename T>
inline T twice_atan2(T sv, T cw, T x) {
  const auto swapped = sv > cw;
  const auto both_zero = (sv == 0.0) & (cw == 0.0);
  T base = splat<T>(0.0), extra = splat<T>(0.0), xr = x;
  if (kMayReduce) {
    const auto reduce = x > kReduceAbove;
    base = reduce ? splat<T>(kPi4) : base;
    extra = reduce ? splat<T>(0.5 * kMoreBits) : extra;
    xr = reduce ? (x - 1.0) / (x + 1.0) : x;
  }
  const T z = xr * xr;
  const T a = base + (xr * (z * atan_numerator(z) / atan_denominator(z)) + xr + extra);
  const T folded = swapped ? (kPi2 - a) + kMoreBits : a;
  return both_zero ? splat<T>(0.0) : 2.0 * folded;
}

// |vec(conj(p) q)|^2 and |w(conj(p) q)| for unit quaternions p, q (w, x, y,
// z). Not symmetric to the last bit: callers pass the lower database frame as p.
template <typename T>
inline void relative_rotation(T p0, T p1, T p2, T p3, T q0, T q1, T q2, T q3, T* vec2, T* abs_w) {
  const T rw = p0 * q0 + p1 * q1 + p2 * q2 + p3 * q3;
  const T rx = p0 * q1 - p1 * q0 - p2 * q3 + p3 * q2;
  const T ry = p0 * q2 + p1 * q3 - p2 * q0 - p3 * q1;
  const T rz = p0 * q3 - p1 * q2 + p2 * q1 - p3 * q0;
  *vec2 = rx * rx + ry * ry + rz * rz;
  *abs_w = rw < 0.0 ? -rw : rw;
}

// theta^2, theta = 2 atan2(|vec(conj(p) q)|, |w(conj(p) q)|): the squared
// geodesic angle between p and q, sign-free, accurate near 0.
inline double angle2(const double* p, const double* q) {
  double vec2, cw;
  relative_rotation(p[0], p[1], p[2], p[3], q[0], q[1], q[2], q[3], &vec2, &cw);
  const double sv = std::sqrt(vec2);
  const double theta = twice_atan2(sv, cw, atan_quotient(sv, cw));
  return theta * theta;
}

}  // namespace mp::joint_angle
