// Decaying rotation offsets applied to a frame's source rotations, four
// joints at a time (offset_blend.h). The vector path repeats the scalar
// arithmetic of rt::exp_q, rt::mul, rt::normalized and the hemisphere test
// operation for operation, left to right as C++ evaluates them, so each lane
// rounds exactly as the scalar code does.
#include "runtime/offset_blend.h"

#include <cmath>

// The vector path needs motion/quatf_sse.h's four-lane forms, which exist
// only where they match the scalar code bit for bit (MP_QUATF_SSE).
#include "motion/quatf_sse.h"

namespace mp::rt {

void blend_offset_joint(int j, const float* src, const float* off, const float* prev, float* out) {
  Q4 q = load_q(src + 4 * j);
  q = normalized(mul(exp_q(load_v(off + 3 * j)), q));
  if (prev) {
    const float* p = prev + 4 * j;
    if (q.w * p[0] + q.x * p[1] + q.y * p[2] + q.z * p[3] < 0) q = {-q.w, -q.x, -q.y, -q.z};
  }
  store_q(q, out + 4 * j);
}

namespace {

void keep_source_joint(int j, const float* src, const float* prev, float* out) {
  Q4 q = load_q(src + 4 * j);
  if (prev) {
    const float* p = prev + 4 * j;
    if (q.w * p[0] + q.x * p[1] + q.y * p[2] + q.z * p[3] < 0) q = {-q.w, -q.x, -q.y, -q.z};
  }
  store_q(q, out + 4 * j);
}

}  // namespace

#if defined(MP_QUATF_SSE)

namespace {

inline Quats4 load_joints(const float* base, const std::int32_t* j, int width) {
  return load_quats4(base + width * j[0], base + width * j[1], base + width * j[2], base + width * j[3]);
}

// Rotations r of joints j[0..3] to out, each kept in its prev hemisphere (if prev).
void store_in_hemisphere(const std::int32_t* j, Quats4 r, const float* prev, float* out) {
  if (prev) r = in_hemisphere(r, load_joints(prev, j, 4));
  store_quats4(r, out + 4 * j[0], out + 4 * j[1], out + 4 * j[2], out + 4 * j[3]);
}

// Four joints j[0..3] whose offsets are all at least 1e-7 rad (exp_q's
// general branch).
bool blend_four(const std::int32_t* j, const float* src, const float* off, const float* prev, float* out) {
  const Quats4 v = load_joints(off, j, 3);  // x, y, z (and a float past each) in the w, x, y lanes
  // exp_q: a = sqrt(x x + y y + z z); tiny offsets take the scalar branch.
  const __m128 a = _mm_sqrt_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(v.w, v.w), _mm_mul_ps(v.x, v.x)), _mm_mul_ps(v.y, v.y)));
  if (_mm_movemask_ps(_mm_cmplt_ps(a, _mm_set1_ps(1e-7f)))) return false;
  alignas(16) float half[4], sn[4], cs[4];
  _mm_store_ps(half, _mm_mul_ps(_mm_set1_ps(0.5f), a));
  for (int i = 0; i < 4; ++i) {
    sn[i] = std::sin(half[i]);
    cs[i] = std::cos(half[i]);
  }
  const __m128 s = _mm_div_ps(_mm_load_ps(sn), a);
  const Quats4 e{_mm_load_ps(cs), _mm_mul_ps(v.w, s), _mm_mul_ps(v.x, s), _mm_mul_ps(v.y, s)};
  store_in_hemisphere(j, normalized(mul(e, load_joints(src, j, 4))), prev, out);
  return true;
}

}  // namespace

void blend_offsets(const std::int32_t* joints, int count, const float* src, const float* off, const float* prev,
                   float* out) {
  int i = 0;
  for (; i + 4 <= count; i += 4)
    if (!blend_four(joints + i, src, off, prev, out))
      for (int k = i; k < i + 4; ++k) blend_offset_joint(joints[k], src, off, prev, out);
  for (; i < count; ++i) blend_offset_joint(joints[i], src, off, prev, out);
}

void keep_sources(const std::int32_t* joints, int count, const float* src, const float* prev, float* out) {
  int i = 0;
  for (; i + 4 <= count; i += 4) {
    const std::int32_t* j = joints + i;
    store_in_hemisphere(j, load_joints(src, j, 4), prev, out);
  }
  for (; i < count; ++i) keep_source_joint(joints[i], src, prev, out);
}

#else

void blend_offsets(const std::int32_t* joints, int count, const float* src, const float* off, const float* prev,
                   float* out) {
  for (int i = 0; i < count; ++i) blend_offset_joint(joints[i], src, off, prev, out);
}

void keep_sources(const std::int32_t* joints, int count, const float* src, const float* prev, float* out) {
  for (int i = 0; i < count; ++i) keep_source_joint(joints[i], src, prev, out);
}

#endif

}  // namespace mp::rt
