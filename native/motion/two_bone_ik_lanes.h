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

#endif

}  // namespace mp::rt
