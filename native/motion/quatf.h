#pragma once
// Single-precision quaternion and vector helpers for the crowd's hot loops
// (storage order w, x, y, z as everywhere in MotionPatch). The runtime works
// in float: its outputs are float32 and double would only double the memory
// traffic per character.
#include <cmath>

namespace mp::rt {

struct V3 {
  float x = 0, y = 0, z = 0;
};
struct Q4 {
  float w = 1, x = 0, y = 0, z = 0;
};

inline V3 operator+(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline V3 operator-(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline V3 operator*(V3 a, float s) { return {a.x * s, a.y * s, a.z * s}; }
inline float dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline float length(V3 a) { return std::sqrt(dot(a, a)); }

inline Q4 load_q(const float* p) { return {p[0], p[1], p[2], p[3]}; }
inline void store_q(Q4 q, float* p) { p[0] = q.w; p[1] = q.x; p[2] = q.y; p[3] = q.z; }
inline V3 load_v(const float* p) { return {p[0], p[1], p[2]}; }
inline void store_v(V3 v, float* p) { p[0] = v.x; p[1] = v.y; p[2] = v.z; }

inline Q4 mul(Q4 a, Q4 b) {
  return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
          a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}
inline Q4 conj(Q4 q) { return {q.w, -q.x, -q.y, -q.z}; }
inline Q4 normalized(Q4 q) {
  const float n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  return {q.w / n, q.x / n, q.y / n, q.z / n};
}

inline V3 rotate(Q4 q, V3 v) {
  // v + 2 w (u x v) + 2 u x (u x v), u = vector part
  const V3 u{q.x, q.y, q.z};
  const V3 t{2 * (u.y * v.z - u.z * v.y), 2 * (u.z * v.x - u.x * v.z), 2 * (u.x * v.y - u.y * v.x)};
  return {v.x + q.w * t.x + (u.y * t.z - u.z * t.y), v.y + q.w * t.y + (u.z * t.x - u.x * t.z),
          v.z + q.w * t.z + (u.x * t.y - u.y * t.x)};
}

inline Q4 yaw_q(float yaw) { return {std::cos(0.5f * yaw), 0, 0, std::sin(0.5f * yaw)}; }

// Rotation vector (axis * angle) of q, on the short way round.
inline V3 log_q(Q4 q) {
  if (q.w < 0) q = {-q.w, -q.x, -q.y, -q.z};
  const float s = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z);
  if (s < 1e-7f) return {2 * q.x, 2 * q.y, 2 * q.z};
  const float k = 2 * std::atan2(s, q.w) / s;
  return {q.x * k, q.y * k, q.z * k};
}

inline Q4 exp_q(V3 v) {
  const float a = length(v);
  if (a < 1e-7f) return normalized({1, 0.5f * v.x, 0.5f * v.y, 0.5f * v.z});
  const float s = std::sin(0.5f * a) / a;
  return {std::cos(0.5f * a), v.x * s, v.y * s, v.z * s};
}

}  // namespace mp::rt
