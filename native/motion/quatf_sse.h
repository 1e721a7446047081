#pragma once
// quatf.h's quaternion arithmetic on SSE registers, the one place for the
// runtime's vector quaternion kernels, in two layouts:
//  * Lanes: one quaternion (w, x, y, z) or vector (x, y, z, 0) per register,
//    for the foot lock's per-leg forward kinematics and IK output;
//  * Quats4: four quaternions, one per lane (a register per component),
//    for pose synthesis' offsets applied four joints at a time
//    (runtime/offset_blend.h), and (with Vecs4, four vectors) for the foot
//    lock's IK on four legs at once.
// Each lane does the same multiplications and additions in the same order
// as quatf.h (a - b as a + (-b), which IEEE arithmetic makes the same; add,
// multiply, divide and square root are exactly rounded whatever the vector
// width), so the results are the same bit for bit. Where the compiler may
// fuse a multiply and an add (__FMA__, e.g. -march=native) the scalar
// code's rounding is the compiler's choice, which no vector form can repeat:
// there, and on processors without SSE2, the plain forms are used
// (MP_QUATF_SSE undefined).
#include "motion/quatf.h"

#if (defined(__SSE2__) || defined(_M_X64)) && !defined(__FMA__)
#include <emmintrin.h>
#include <xmmintrin.h>
#define MP_QUATF_SSE 1
#endif

namespace mp::rt {

#ifdef MP_QUATF_SSE

// A quaternion (w, x, y, z) or a vector (x, y, z, 0) in one register.
using Lanes = __m128;

inline Lanes lanes(Q4 q) { return _mm_setr_ps(q.w, q.x, q.y, q.z); }
inline Lanes lanes(V3 v) { return _mm_setr_ps(v.x, v.y, v.z, 0.0f); }
inline Lanes load_lanes(const float* p) { return _mm_loadu_ps(p); }  // four floats: a Q4, or (x, y, z, 0)
inline void store_lanes(Lanes a, float* p) { _mm_storeu_ps(p, a); }
inline Q4 to_q4(Lanes a) {
  Q4 q;
  _mm_storeu_ps(&q.w, a);
  return q;
}
inline V3 to_v3(Lanes a) {
  alignas(16) float f[4];
  _mm_store_ps(f, a);
  return {f[0], f[1], f[2]};
}

namespace sse_detail {
inline Lanes flip(Lanes a, float s0, float s1, float s2, float s3) {  // sign changes (exact)
  return _mm_xor_ps(a, _mm_setr_ps(s0 < 0 ? -0.0f : 0.0f, s1 < 0 ? -0.0f : 0.0f, s2 < 0 ? -0.0f : 0.0f,
                                   s3 < 0 ? -0.0f : 0.0f));
}
template <int I>
inline Lanes broadcast(Lanes a) {
  return _mm_shuffle_ps(a, a, _MM_SHUFFLE(I, I, I, I));
}
}  // namespace sse_detail

// mul(a, b) of quatf.h: per lane a.w b + a.x (..) + a.y (..) + a.z (..), left to right.
inline Lanes mul(Lanes a, Lanes b) {
  using namespace sse_detail;
  const Lanes t1 = flip(_mm_shuffle_ps(b, b, _MM_SHUFFLE(2, 3, 0, 1)), -1, 1, -1, 1);  // -bx  bw -bz  by
  const Lanes t2 = flip(_mm_shuffle_ps(b, b, _MM_SHUFFLE(1, 0, 3, 2)), -1, 1, 1, -1);  // -by  bz  bw -bx
  const Lanes t3 = flip(_mm_shuffle_ps(b, b, _MM_SHUFFLE(0, 1, 2, 3)), -1, -1, 1, 1);  // -bz -by  bx  bw
  Lanes r = _mm_mul_ps(broadcast<0>(a), b);
  r = _mm_add_ps(r, _mm_mul_ps(broadcast<1>(a), t1));
  r = _mm_add_ps(r, _mm_mul_ps(broadcast<2>(a), t2));
  return _mm_add_ps(r, _mm_mul_ps(broadcast<3>(a), t3));
}

// a x b on vectors (x, y, z, _): a.yzx b.zxy - a.zxy b.yzx.
inline Lanes cross(Lanes a, Lanes b) {
  const Lanes a1 = _mm_shuffle_ps(a, a, _MM_SHUFFLE(3, 0, 2, 1)), b1 = _mm_shuffle_ps(b, b, _MM_SHUFFLE(3, 1, 0, 2));
  const Lanes a2 = _mm_shuffle_ps(a, a, _MM_SHUFFLE(3, 1, 0, 2)), b2 = _mm_shuffle_ps(b, b, _MM_SHUFFLE(3, 0, 2, 1));
  return _mm_sub_ps(_mm_mul_ps(a1, b1), _mm_mul_ps(a2, b2));
}

// rotate(q, v) of quatf.h: t = 2 (u x v), v + w t + u x t.
inline Lanes rotate(Lanes q, Lanes v) {
  const Lanes u = _mm_shuffle_ps(q, q, _MM_SHUFFLE(0, 3, 2, 1));  // x y z w: the vector part in lanes 0..2
  const Lanes t = _mm_mul_ps(_mm_set1_ps(2.0f), cross(u, v));
  return _mm_add_ps(_mm_add_ps(v, _mm_mul_ps(sse_detail::broadcast<0>(q), t)), cross(u, t));
}

inline Lanes conj(Lanes q) { return sse_detail::flip(q, 1, -1, -1, -1); }
inline Lanes add(Lanes a, Lanes b) { return _mm_add_ps(a, b); }

#else

// Without SSE: four floats, the same lane meaning, quatf.h's own arithmetic.
struct Lanes {
  float f[4];
};
inline Lanes lanes(Q4 q) { return {{q.w, q.x, q.y, q.z}}; }
inline Lanes lanes(V3 v) { return {{v.x, v.y, v.z, 0.0f}}; }
inline Lanes load_lanes(const float* p) { return {{p[0], p[1], p[2], p[3]}}; }
inline void store_lanes(Lanes a, float* p) {
  for (int i = 0; i < 4; ++i) p[i] = a.f[i];
}
inline Lanes add(Lanes a, Lanes b) { return {{a.f[0] + b.f[0], a.f[1] + b.f[1], a.f[2] + b.f[2], a.f[3] + b.f[3]}}; }
inline Q4 to_q4(Lanes a) { return {a.f[0], a.f[1], a.f[2], a.f[3]}; }
inline V3 to_v3(Lanes a) { return {a.f[0], a.f[1], a.f[2]}; }
inline Lanes mul(Lanes a, Lanes b) { return lanes(mul(to_q4(a), to_q4(b))); }
inline Lanes rotate(Lanes q, Lanes v) { return lanes(rotate(to_q4(q), to_v3(v))); }
inline Lanes conj(Lanes q) { return lanes(conj(to_q4(q))); }

#endif

#ifdef MP_QUATF_SSE

// quatf.h's normalized: the squares summed left to right in the low lane
// (((ww + xx) + yy) + zz), its square root, one division per lane.
inline Lanes normalized(Lanes q) {
  const Lanes sq = _mm_mul_ps(q, q);
  Lanes sum = _mm_add_ss(sq, _mm_shuffle_ps(sq, sq, _MM_SHUFFLE(1, 1, 1, 1)));
  sum = _mm_add_ss(sum, _mm_movehl_ps(sq, sq));
  sum = _mm_add_ss(sum, _mm_shuffle_ps(sq, sq, _MM_SHUFFLE(3, 3, 3, 3)));
  return _mm_div_ps(q, sse_detail::broadcast<0>(_mm_sqrt_ss(sum)));
}

// Stores q over the quaternion at p, negated where dot(q, p) < 0 (that sum
// left to right, as (((w pw + x px) + y py) + z pz)): q on p's side.
inline void store_near(Lanes q, float* p) {
  const Lanes old = _mm_loadu_ps(p), prod = _mm_mul_ps(q, old);
  Lanes sum = _mm_add_ss(prod, _mm_shuffle_ps(prod, prod, _MM_SHUFFLE(1, 1, 1, 1)));
  sum = _mm_add_ss(sum, _mm_movehl_ps(prod, prod));
  sum = _mm_add_ss(sum, _mm_shuffle_ps(prod, prod, _MM_SHUFFLE(3, 3, 3, 3)));
  const Lanes flip = _mm_and_ps(_mm_cmplt_ps(sse_detail::broadcast<0>(sum), _mm_setzero_ps()), _mm_set1_ps(-0.0f));
  _mm_storeu_ps(p, _mm_xor_ps(q, flip));
}

// Lanes 0..2 into a V3 (no round trip through the stack).
inline void store_v3(Lanes a, V3* p) {
  _mm_storel_pi(reinterpret_cast<__m64*>(&p->x), a);
  _mm_store_ss(&p->z, _mm_movehl_ps(a, a));
}

#else

// quatf.h's normalized (a division per lane either way).
inline Lanes normalized(Lanes q) { return lanes(normalized(to_q4(q))); }
inline void store_v3(Lanes a, V3* p) { *p = to_v3(a); }
inline void store_near(Lanes q, float* p) {
  Q4 r = to_q4(q);
  if (r.w * p[0] + r.x * p[1] + r.y * p[2] + r.z * p[3] < 0) r = {-r.w, -r.x, -r.y, -r.z};
  store_q(r, p);
}

#endif

#ifdef MP_QUATF_SSE

// Four quaternions, one per lane: w, x, y, z hold that component of each.
struct Quats4 {
  __m128 w, x, y, z;
};

// Four rows of four floats (a quaternion, or a vector and one more float) as
// columns, and back.
inline Quats4 load_quats4(const float* p0, const float* p1, const float* p2, const float* p3) {
  Quats4 r{_mm_loadu_ps(p0), _mm_loadu_ps(p1), _mm_loadu_ps(p2), _mm_loadu_ps(p3)};
  _MM_TRANSPOSE4_PS(r.w, r.x, r.y, r.z);
  return r;
}
inline void store_quats4(Quats4 r, float* p0, float* p1, float* p2, float* p3) {
  _MM_TRANSPOSE4_PS(r.w, r.x, r.y, r.z);
  _mm_storeu_ps(p0, r.w);
  _mm_storeu_ps(p1, r.x);
  _mm_storeu_ps(p2, r.y);
  _mm_storeu_ps(p3, r.z);
}

// quatf.h's mul, term by term in its order, per lane.
inline Quats4 mul(const Quats4& a, const Quats4& b) {
  return {_mm_sub_ps(_mm_sub_ps(_mm_sub_ps(_mm_mul_ps(a.w, b.w), _mm_mul_ps(a.x, b.x)), _mm_mul_ps(a.y, b.y)), _mm_mul_ps(a.z, b.z)),
          _mm_sub_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(a.w, b.x), _mm_mul_ps(a.x, b.w)), _mm_mul_ps(a.y, b.z)), _mm_mul_ps(a.z, b.y)),
          _mm_add_ps(_mm_add_ps(_mm_sub_ps(_mm_mul_ps(a.w, b.y), _mm_mul_ps(a.x, b.z)), _mm_mul_ps(a.y, b.w)), _mm_mul_ps(a.z, b.x)),
          _mm_add_ps(_mm_sub_ps(_mm_add_ps(_mm_mul_ps(a.w, b.z), _mm_mul_ps(a.x, b.y)), _mm_mul_ps(a.y, b.x)), _mm_mul_ps(a.z, b.w))};
}

// a.w b.w + a.x b.x + a.y b.y + a.z b.z per lane, left to right.
inline __m128 dot(const Quats4& a, const Quats4& b) {
  return _mm_add_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(a.w, b.w), _mm_mul_ps(a.x, b.x)), _mm_mul_ps(a.y, b.y)), _mm_mul_ps(a.z, b.z));
}

// quatf.h's normalized per lane.
inline Quats4 normalized(const Quats4& q) {
  const __m128 n = _mm_sqrt_ps(dot(q, q));
  return {_mm_div_ps(q.w, n), _mm_div_ps(q.x, n), _mm_div_ps(q.y, n), _mm_div_ps(q.z, n)};
}

// The lanes where dot(q, toward) < 0 negated (a sign flip of all four
// components, exactly what negating them does): q kept in toward's hemisphere.
inline Quats4 in_hemisphere(const Quats4& q, const Quats4& toward) {
  const __m128 flip = _mm_and_ps(_mm_cmplt_ps(dot(q, toward), _mm_setzero_ps()), _mm_set1_ps(-0.0f));
  return {_mm_xor_ps(q.w, flip), _mm_xor_ps(q.x, flip), _mm_xor_ps(q.y, flip), _mm_xor_ps(q.z, flip)};
}

inline Quats4 conj(const Quats4& q) {
  const __m128 sign = _mm_set1_ps(-0.0f);
  return {q.w, _mm_xor_ps(q.x, sign), _mm_xor_ps(q.y, sign), _mm_xor_ps(q.z, sign)};
}

// Four vectors, one per lane (a register per component), for the foot
// lock's IK on four legs at once (motion/two_bone_ik_lanes.h).
struct Vecs4 {
  __m128 x, y, z;
};

// Four rows (x, y, z, _) as columns.
inline Vecs4 load_vecs4(const float* p0, const float* p1, const float* p2, const float* p3) {
  const Quats4 r = load_quats4(p0, p1, p2, p3);
  return {r.w, r.x, r.y};
}
inline Vecs4 add(const Vecs4& a, const Vecs4& b) {
  return {_mm_add_ps(a.x, b.x), _mm_add_ps(a.y, b.y), _mm_add_ps(a.z, b.z)};
}
inline Vecs4 sub(const Vecs4& a, const Vecs4& b) {
  return {_mm_sub_ps(a.x, b.x), _mm_sub_ps(a.y, b.y), _mm_sub_ps(a.z, b.z)};
}
inline Vecs4 scale(const Vecs4& a, __m128 s) { return {_mm_mul_ps(a.x, s), _mm_mul_ps(a.y, s), _mm_mul_ps(a.z, s)}; }
// a x b per lane: the same three differences as the Lanes form.
inline Vecs4 cross(const Vecs4& a, const Vecs4& b) {
  return {_mm_sub_ps(_mm_mul_ps(a.y, b.z), _mm_mul_ps(a.z, b.y)), _mm_sub_ps(_mm_mul_ps(a.z, b.x), _mm_mul_ps(a.x, b.z)),
          _mm_sub_ps(_mm_mul_ps(a.x, b.y), _mm_mul_ps(a.y, b.x))};
}

// rotate(q, v) of quatf.h per lane: t = 2 (u x v), (v + w t) + u x t.
inline Vecs4 rotate(const Quats4& q, const Vecs4& v) {
  const Vecs4 u{q.x, q.y, q.z};
  const Vecs4 t = scale(cross(u, v), _mm_set1_ps(2.0f));
  return add(add(v, scale(t, q.w)), cross(u, t));
}

// Lanes 0..2 of each of four rows (x, y, z, _) back to four V3.
inline void store_vecs4(const Vecs4& v, V3* p0, V3* p1, V3* p2, V3* p3) {
  Quats4 r{v.x, v.y, v.z, _mm_setzero_ps()};
  _MM_TRANSPOSE4_PS(r.w, r.x, r.y, r.z);
  store_v3(r.w, p0);
  store_v3(r.x, p1);
  store_v3(r.y, p2);
  store_v3(r.z, p3);
}

#endif

}  // namespace mp::rt
