#pragma once
// quatf.h's quaternion product and rotation on four-lane registers, for the
// foot lock's per-leg forward kinematics and IK output (its hot loop). Each
// lane does the same multiplications and additions in the same order as
// quatf.h (a - b as a + (-b), which IEEE arithmetic makes the same), so the
// results are the same bit for bit; on processors without SSE the plain
// forms are used.
#include "motion/quatf.h"

#if defined(__SSE__) || defined(_M_X64) || (defined(_M_IX86_FP) && _M_IX86_FP >= 1)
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
inline Lanes add(Lanes a, Lanes b) { return {{a.f[0] + b.f[0], a.f[1] + b.f[1], a.f[2] + b.f[2], a.f[3] + b.f[3]}}; }
inline Q4 to_q4(Lanes a) { return {a.f[0], a.f[1], a.f[2], a.f[3]}; }
inline V3 to_v3(Lanes a) { return {a.f[0], a.f[1], a.f[2]}; }
inline Lanes mul(Lanes a, Lanes b) { return lanes(mul(to_q4(a), to_q4(b))); }
inline Lanes rotate(Lanes q, Lanes v) { return lanes(rotate(to_q4(q), to_v3(v))); }
inline Lanes conj(Lanes q) { return lanes(conj(to_q4(q))); }

#endif

// quatf.h's normalized (a division per lane either way).
inline Lanes normalized(Lanes q) { return lanes(normalized(to_q4(q))); }

}  // namespace mp::rt
