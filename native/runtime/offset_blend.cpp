// Decaying rotation offsets applied to a frame's source rotations, four
// joints at a time (offset_blend.h). The vector path repeats the scalar
// arithmetic of rt::exp_q, rt::mul, rt::normalized and the hemisphere test
// operation for operation, left to right as C++ evaluates them, so each lane
// rounds exactly as the scalar code does.
#include "runtime/offset_blend.h"

#include <cmath>

#include "motion/quatf.h"

// Where the compiler may fuse a multiply and an add (FMA targets, e.g.
// -march=native), the scalar code's rounding is the compiler's choice and
// the vector path could not repeat it: those builds run the scalar loop.
#if defined(__SSE2__) && !defined(__FMA__)
#define MP_OFFSET_BLEND_SSE 1
#include <emmintrin.h>
#include <xmmintrin.h>
#endif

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

#if defined(MP_OFFSET_BLEND_SSE)

namespace {

// Four rows of four floats (row i at p + stride_i) as four columns.
struct Cols {
  __m128 a, b, c, d;
};

inline Cols load_cols(const float* p0, const float* p1, const float* p2, const float* p3) {
  Cols r{_mm_loadu_ps(p0), _mm_loadu_ps(p1), _mm_loadu_ps(p2), _mm_loadu_ps(p3)};
  _MM_TRANSPOSE4_PS(r.a, r.b, r.c, r.d);
  return r;
}

// Rotations r (as columns) of joints j[0..3] to out, each kept in its prev
// hemisphere (if prev): a negative dot flips the sign bit of all four
// components, as negating them does.
void store_in_hemisphere(const std::int32_t* j, Cols r, const float* prev, float* out) {
  if (prev) {
    const Cols p = load_cols(prev + 4 * j[0], prev + 4 * j[1], prev + 4 * j[2], prev + 4 * j[3]);
    const __m128 dot = _mm_add_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(r.a, p.a), _mm_mul_ps(r.b, p.b)), _mm_mul_ps(r.c, p.c)), _mm_mul_ps(r.d, p.d));
    const __m128 flip = _mm_and_ps(_mm_cmplt_ps(dot, _mm_setzero_ps()), _mm_set1_ps(-0.0f));
    r = {_mm_xor_ps(r.a, flip), _mm_xor_ps(r.b, flip), _mm_xor_ps(r.c, flip), _mm_xor_ps(r.d, flip)};
  }
  _MM_TRANSPOSE4_PS(r.a, r.b, r.c, r.d);
  _mm_storeu_ps(out + 4 * j[0], r.a);
  _mm_storeu_ps(out + 4 * j[1], r.b);
  _mm_storeu_ps(out + 4 * j[2], r.c);
  _mm_storeu_ps(out + 4 * j[3], r.d);
}

// Four joints j[0..3] whose offsets are all at least 1e-7 rad (exp_q's
// general branch).
bool blend_four(const std::int32_t* j, const float* src, const float* off, const float* prev, float* out) {
  const Cols v = load_cols(off + 3 * j[0], off + 3 * j[1], off + 3 * j[2], off + 3 * j[3]);
  // exp_q: a = sqrt(x x + y y + z z); tiny offsets take the scalar branch.
  const __m128 a = _mm_sqrt_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(v.a, v.a), _mm_mul_ps(v.b, v.b)), _mm_mul_ps(v.c, v.c)));
  if (_mm_movemask_ps(_mm_cmplt_ps(a, _mm_set1_ps(1e-7f)))) return false;
  alignas(16) float half[4], sn[4], cs[4];
  _mm_store_ps(half, _mm_mul_ps(_mm_set1_ps(0.5f), a));
  for (int i = 0; i < 4; ++i) {
    sn[i] = std::sin(half[i]);
    cs[i] = std::cos(half[i]);
  }
  const __m128 s = _mm_div_ps(_mm_load_ps(sn), a);
  const __m128 ew = _mm_load_ps(cs), ex = _mm_mul_ps(v.a, s), ey = _mm_mul_ps(v.b, s), ez = _mm_mul_ps(v.c, s);
  const Cols q = load_cols(src + 4 * j[0], src + 4 * j[1], src + 4 * j[2], src + 4 * j[3]);
  // mul(e, q), term by term in rt::mul's order.
  const __m128 mw = _mm_sub_ps(_mm_sub_ps(_mm_sub_ps(_mm_mul_ps(ew, q.a), _mm_mul_ps(ex, q.b)), _mm_mul_ps(ey, q.c)), _mm_mul_ps(ez, q.d));
  const __m128 mx = _mm_sub_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(ew, q.b), _mm_mul_ps(ex, q.a)), _mm_mul_ps(ey, q.d)), _mm_mul_ps(ez, q.c));
  const __m128 my = _mm_add_ps(_mm_add_ps(_mm_sub_ps(_mm_mul_ps(ew, q.c), _mm_mul_ps(ex, q.d)), _mm_mul_ps(ey, q.a)), _mm_mul_ps(ez, q.b));
  const __m128 mz = _mm_add_ps(_mm_sub_ps(_mm_add_ps(_mm_mul_ps(ew, q.d), _mm_mul_ps(ex, q.c)), _mm_mul_ps(ey, q.b)), _mm_mul_ps(ez, q.a));
  // normalized
  const __m128 n = _mm_sqrt_ps(_mm_add_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(mw, mw), _mm_mul_ps(mx, mx)), _mm_mul_ps(my, my)), _mm_mul_ps(mz, mz)));
  Cols r{_mm_div_ps(mw, n), _mm_div_ps(mx, n), _mm_div_ps(my, n), _mm_div_ps(mz, n)};
  store_in_hemisphere(j, r, prev, out);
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
    store_in_hemisphere(j, load_cols(src + 4 * j[0], src + 4 * j[1], src + 4 * j[2], src + 4 * j[3]), prev, out);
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
