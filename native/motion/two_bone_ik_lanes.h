#pragma once
// hinge_two_bone_ik_t<float> (motion/two_bone_ik.h) on four-lane registers
// (motion/quatf_sse.h): the foot lock runs it per character and frame. The
// same operations in the same order as the Eigen form, so the same bits: a
// 3-vector's dot product and squared norm are Eigen's unrolled x + (y + z),
// its cross product the same three differences, the swing's normalisation
// Eigen's four-float (xx + zz) + (yy + ww). A test compares both forms bit
// for bit (native/tests/test_motion.cpp). Without MP_QUATF_SSE it is the
// Eigen form itself.
#include <algorithm>
#include <cmath>

#include "motion/quatf_sse.h"
#include "motion/two_bone_ik.h"

namespace mp::rt {

#ifdef MP_QUATF_SSE

namespace ik_detail {

// Eigen's unrolled sum of a 3-vector's products: x + (y + z).
inline float dot3(Lanes a, Lanes b) {
  const Lanes p = _mm_mul_ps(a, b);
  const Lanes yz = _mm_add_ss(_mm_shuffle_ps(p, p, _MM_SHUFFLE(1, 1, 1, 1)), _mm_movehl_ps(p, p));
  return _mm_cvtss_f32(_mm_add_ss(p, yz));
}
inline Lanes scale(Lanes a, float s) { return _mm_mul_ps(a, _mm_set1_ps(s)); }

// Eigen's Quaternion(w, v).normalized(): its coefficients are stored (x, y,
// z, w), their squares summed as (xx + zz) + (yy + ww), then divided.
inline Lanes normalized_quat(float w, Lanes v) {
  const Lanes q = _mm_shuffle_ps(_mm_unpacklo_ps(_mm_set_ss(w), v), v, _MM_SHUFFLE(2, 1, 1, 0));  // w x y z
  const Lanes sq = _mm_mul_ps(q, q);                                                              // ww xx yy zz
  const Lanes xz = _mm_add_ss(_mm_shuffle_ps(sq, sq, _MM_SHUFFLE(1, 1, 1, 1)), _mm_shuffle_ps(sq, sq, _MM_SHUFFLE(3, 3, 3, 3)));
  const Lanes yw = _mm_add_ss(_mm_movehl_ps(sq, sq), sq);
  return _mm_div_ps(q, sse_detail::broadcast<0>(_mm_sqrt_ss(_mm_add_ss(xz, yw))));
}

}  // namespace ik_detail

// hinge_two_bone_ik_t<float> with vectors (x, y, z, _) and the outputs as
// quaternions (w, x, y, z); false (outputs unset) where it returns false.
inline bool hinge_two_bone_ik_lanes(Lanes root, Lanes mid, Lanes end, Lanes goal, Lanes axis, Lanes* d_upper,
                                    Lanes* d_knee) {
  using namespace ik_detail;
  const Lanes u = _mm_sub_ps(root, mid), v = _mm_sub_ps(end, mid);
  const float a2 = dot3(u, u), b2 = dot3(v, v), a = std::sqrt(a2), b = std::sqrt(b2);
  if (a < float(1e-9) || b < float(1e-9)) return false;
  const float lo = std::abs(a - b) + float(1e-6) * (a + b), hi = (a + b) * (1.0f - float(1e-6));
  const Lanes to = _mm_sub_ps(goal, root);
  const float tt = dot3(to, to), d = std::clamp(std::sqrt(tt), lo, hi);
  const Lanes vp = scale(axis, dot3(axis, v)), vq = _mm_sub_ps(v, vp), vr = cross(axis, vq);
  const float A = dot3(u, vp), B = dot3(u, vq), C = dot3(u, vr), rho = std::sqrt(B * B + C * C);
  if (rho < float(1e-6) * a * b) return false;
  const float c = (0.5f * (a2 + b2 - d * d) - A) / rho;
  if (c < -1.0f || c > 1.0f) return false;
  const float s = std::sqrt(1.0f - c * c), cp = B / rho, sp = C / rho;
  const float cos1 = cp * c - sp * s, sin1 = sp * c + cp * s, cos2 = cp * c + sp * s, sin2 = sp * c - cp * s;
  const float bp = dot3(axis, cross(u, vp)), bq = dot3(axis, cross(u, vq)), br = dot3(axis, cross(u, vr));
  const bool pos1 = bp + cos1 * bq + sin1 * br > 0, pos2 = bp + cos2 * bq + sin2 * br > 0;
  const bool first = pos1 != pos2 ? pos1 : cos1 >= cos2;
  const float co = first ? cos1 : cos2, si = first ? sin1 : sin2;
  const float hc = std::sqrt(std::max(0.0f, 0.5f * (1.0f + co)));
  const float hs = std::copysign(std::sqrt(std::max(0.0f, 0.5f * (1.0f - co))), si);
  *d_knee = _mm_shuffle_ps(_mm_unpacklo_ps(_mm_set_ss(hc), scale(axis, hs)), scale(axis, hs), _MM_SHUFFLE(2, 1, 1, 0));
  const Lanes from = _mm_sub_ps(_mm_add_ps(_mm_add_ps(_mm_add_ps(mid, vp), scale(vq, co)), scale(vr, si)), root);
  const float ff = dot3(from, from);
  *d_upper = _mm_setr_ps(1, 0, 0, 0);
  if (ff > float(1e-24) && tt > float(1e-24)) {
    const float w = std::sqrt(ff * tt) + dot3(from, to);
    if (w > float(1e-6) * std::sqrt(ff * tt)) {
      *d_upper = normalized_quat(w, cross(from, to));
    } else {  // nearly opposite: any perpendicular axis (Eigen's own choice)
      const V3 f = to_v3(from), t = to_v3(to);
      const Eigen::Quaternionf q =
          Eigen::Quaternionf::FromTwoVectors(Eigen::Vector3f(f.x, f.y, f.z), Eigen::Vector3f(t.x, t.y, t.z));
      *d_upper = _mm_setr_ps(q.w(), q.x(), q.y(), q.z());
    }
  }
  return true;
}

namespace ik_detail {

// Eigen's x + (y + z) of a 3-vector's products, per lane.
inline __m128 dot3(const Vecs4& a, const Vecs4& b) {
  return _mm_add_ps(_mm_mul_ps(a.x, b.x), _mm_add_ps(_mm_mul_ps(a.y, b.y), _mm_mul_ps(a.z, b.z)));
}
inline __m128 select(__m128 mask, __m128 yes, __m128 no) {
  return _mm_or_ps(_mm_and_ps(mask, yes), _mm_andnot_ps(mask, no));
}
inline __m128 splat(float f) { return _mm_set1_ps(f); }

}  // namespace ik_detail

// hinge_two_bone_ik_t<float> on four legs at once, one per lane, each lane
// the scalar operations in their order (std::clamp, std::max(0, x) and
// std::copysign as masks, which give the same bits). Returns the mask of
// the lanes solved (bit i: lane i); the others, where the scalar form
// refuses or its swing is nearly opposite (Eigen's own perpendicular, left
// to the one-leg form), have their outputs unset.
inline int hinge_two_bone_ik_quads(const Vecs4& root, const Vecs4& mid, const Vecs4& end, const Vecs4& goal,
                                   const Vecs4& axis, Quats4* d_upper, Quats4* d_knee) {
  using namespace ik_detail;
  const Vecs4 u = sub(root, mid), v = sub(end, mid);
  const __m128 a2 = dot3(u, u), b2 = dot3(v, v), a = _mm_sqrt_ps(a2), b = _mm_sqrt_ps(b2);
  // ok: the lanes not refused so far (the scalar `x < limit` fails as `not less than` passes, NaN included).
  __m128 ok = _mm_and_ps(_mm_cmpnlt_ps(a, splat(float(1e-9))), _mm_cmpnlt_ps(b, splat(float(1e-9))));
  const __m128 sum = _mm_add_ps(a, b);
  const __m128 lo = _mm_add_ps(_mm_andnot_ps(splat(-0.0f), _mm_sub_ps(a, b)), _mm_mul_ps(splat(float(1e-6)), sum));
  const __m128 hi = _mm_mul_ps(sum, splat(1.0f - float(1e-6)));
  const Vecs4 to = sub(goal, root);
  const __m128 tt = dot3(to, to), dist = _mm_sqrt_ps(tt);
  const __m128 d = select(_mm_cmplt_ps(dist, lo), lo, select(_mm_cmplt_ps(hi, dist), hi, dist));  // std::clamp
  const Vecs4 vp = scale(axis, dot3(axis, v)), vq = sub(v, vp), vr = cross(axis, vq);
  const __m128 A = dot3(u, vp), B = dot3(u, vq), C = dot3(u, vr);
  const __m128 rho = _mm_sqrt_ps(_mm_add_ps(_mm_mul_ps(B, B), _mm_mul_ps(C, C)));
  ok = _mm_and_ps(ok, _mm_cmpnlt_ps(rho, _mm_mul_ps(_mm_mul_ps(splat(float(1e-6)), a), b)));
  const __m128 c =
      _mm_div_ps(_mm_sub_ps(_mm_mul_ps(splat(0.5f), _mm_sub_ps(_mm_add_ps(a2, b2), _mm_mul_ps(d, d))), A), rho);
  ok = _mm_and_ps(ok, _mm_and_ps(_mm_cmpnlt_ps(c, splat(-1.0f)), _mm_cmpngt_ps(c, splat(1.0f))));
  const __m128 s = _mm_sqrt_ps(_mm_sub_ps(splat(1.0f), _mm_mul_ps(c, c)));
  const __m128 cp = _mm_div_ps(B, rho), sp = _mm_div_ps(C, rho);
  const __m128 cos1 = _mm_sub_ps(_mm_mul_ps(cp, c), _mm_mul_ps(sp, s)), sin1 = _mm_add_ps(_mm_mul_ps(sp, c), _mm_mul_ps(cp, s));
  const __m128 cos2 = _mm_add_ps(_mm_mul_ps(cp, c), _mm_mul_ps(sp, s)), sin2 = _mm_sub_ps(_mm_mul_ps(sp, c), _mm_mul_ps(cp, s));
  const __m128 bp = dot3(axis, cross(u, vp)), bq = dot3(axis, cross(u, vq)), br = dot3(axis, cross(u, vr));
  const __m128 zero = _mm_setzero_ps();
  const __m128 pos1 = _mm_cmpgt_ps(_mm_add_ps(_mm_add_ps(bp, _mm_mul_ps(cos1, bq)), _mm_mul_ps(sin1, br)), zero);
  const __m128 pos2 = _mm_cmpgt_ps(_mm_add_ps(_mm_add_ps(bp, _mm_mul_ps(cos2, bq)), _mm_mul_ps(sin2, br)), zero);
  const __m128 first = select(_mm_xor_ps(pos1, pos2), pos1, _mm_cmpge_ps(cos1, cos2));
  const __m128 co = select(first, cos1, cos2), si = select(first, sin1, sin2);
  // std::max(0, x) is x where 0 < x, else 0: maxps(x, 0) returns its second operand unless x > 0.
  const __m128 hc = _mm_sqrt_ps(_mm_max_ps(_mm_mul_ps(splat(0.5f), _mm_add_ps(splat(1.0f), co)), zero));
  const __m128 hs_abs = _mm_sqrt_ps(_mm_max_ps(_mm_mul_ps(splat(0.5f), _mm_sub_ps(splat(1.0f), co)), zero));
  const __m128 hs = _mm_or_ps(_mm_andnot_ps(splat(-0.0f), hs_abs), _mm_and_ps(splat(-0.0f), si));  // std::copysign
  *d_knee = Quats4{hc, _mm_mul_ps(axis.x, hs), _mm_mul_ps(axis.y, hs), _mm_mul_ps(axis.z, hs)};
  const Vecs4 from = sub(add(add(add(mid, vp), scale(vq, co)), scale(vr, si)), root);
  const __m128 ff = dot3(from, from);
  const __m128 swings = _mm_and_ps(_mm_cmpgt_ps(ff, splat(float(1e-24))), _mm_cmpgt_ps(tt, splat(float(1e-24))));
  const __m128 n = _mm_sqrt_ps(_mm_mul_ps(ff, tt)), w = _mm_add_ps(n, dot3(from, to));
  const __m128 apart = _mm_cmpgt_ps(w, _mm_mul_ps(splat(float(1e-6)), n));
  ok = _mm_andnot_ps(_mm_andnot_ps(apart, swings), ok);  // nearly opposite: the one-leg form's
  // Eigen's normalized(): (xx + zz) + (yy + ww), then a division per coefficient.
  const Vecs4 x = cross(from, to);
  const __m128 norm = _mm_sqrt_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(x.x, x.x), _mm_mul_ps(x.z, x.z)),
                                             _mm_add_ps(_mm_mul_ps(x.y, x.y), _mm_mul_ps(w, w))));
  *d_upper = Quats4{select(swings, _mm_div_ps(w, norm), splat(1.0f)), _mm_and_ps(swings, _mm_div_ps(x.x, norm)),
                    _mm_and_ps(swings, _mm_div_ps(x.y, norm)), _mm_and_ps(swings, _mm_div_ps(x.z, norm))};
  return _mm_movemask_ps(ok);
}

#endif

}  // namespace mp::rt
