#include "runtime/blend_window.h"

#include <algorithm>
#include <cmath>

namespace mp {

namespace {

// Per joint: the farthest any descendant (or the joint itself) lies from it at rest [m].
std::vector<float> joint_levers(const MeasureSetup& m) {
  const size_t J = m.parents.size();
  std::vector<float> reach(J, 0.f);
  // Parents come first: walking backwards, every child is final before its parent reads it.
  for (size_t j = J; j-- > 1;) {
    const int p = m.parents[j];
    if (p >= 0) reach[static_cast<size_t>(p)] = std::max(reach[static_cast<size_t>(p)], reach[j] + rt::length(m.offsets[j]));
  }
  return reach;
}

rt::V3 cross(rt::V3 a, rt::V3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }

float norm3(const float* v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

}  // namespace

BlendWindow make_blend_window(const Library& lib, const MeasureSetup& setup, double halflife) {
  BlendWindow w;
  if (!(halflife > 0)) return w;
  w.base_rate = static_cast<float>(2.0 * 0.69314718056 / halflife);
  w.min_rate = static_cast<float>(w.base_rate / BlendWindow::kLongest);
  const MotionStats src = measure_source(lib, setup, 1000);
  // Histogram accel is per frame^2; the budget is kept per s^2.
  w.accel_budget = static_cast<float>(BlendWindow::kAccelShare * src.accel.percentile(0.999) * setup.fps * setup.fps);
  w.lever = joint_levers(setup);
  if (!w.lever.empty()) w.lever[0] = w.lever[static_cast<size_t>(setup.pelvis)];  // slot 0 turns the pelvis
  return w;
}

float junction_rate(const BlendWindow& w, const float* off_x, const float* off_v, int J, const std::uint8_t* skip) {
  if (w.accel_budget <= 0) return w.base_rate;
  float x = norm3(off_x + 3 * J), v = norm3(off_v + 3 * J);  // the root position
  for (int j = 0; j < J; ++j) {
    if (skip[j]) continue;
    const float r = w.lever[static_cast<size_t>(j)];
    x = std::max(x, r * norm3(off_x + 3 * j));
    v = std::max(v, r * norm3(off_v + 3 * j));
  }
  // The largest rate y with y^2 x + 2 y v <= budget.
  const float a = w.accel_budget;
  const float y = x > 1e-9f ? (std::sqrt(v * v + x * a) - v) / x : v > 1e-9f ? a / (2 * v) : w.base_rate;
  return std::clamp(y, w.min_rate, w.base_rate);
}

rt::V3 offset_rate_for_turn(rt::V3 x, rt::V3 w) {
  // J_l^-1(x) = I - [x]/2 + (1/t^2 - (1 + cos t) / (2 t sin t)) [x]^2, t = |x|;
  // t is kept below pi, where the series stays finite.
  const float t = std::min(rt::length(x), 3.0f);
  const float c = t < 1e-3f ? 1.0f / 12 : 1.0f / (t * t) - (1 + std::cos(t)) / (2 * t * std::sin(t));
  const rt::V3 xw = cross(x, w);
  return w - xw * 0.5f + cross(x, xw) * c;
}

}  // namespace mp
