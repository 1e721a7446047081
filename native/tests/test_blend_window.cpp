// Junction blend windows (runtime/blend_window.h): the rate keeps the
// spring's junction acceleration y^2 x + 2 y v within the budget, never
// faster than the base half-life, never slower than the longest window.
#include <cmath>
#include <vector>

#include "check.h"
#include "runtime/blend_window.h"

using namespace mp;

namespace {

BlendWindow window_of(float budget) {
  BlendWindow w;
  w.base_rate = static_cast<float>(2.0 * 0.69314718056 / 0.07);
  w.min_rate = static_cast<float>(w.base_rate / BlendWindow::kLongest);
  w.accel_budget = budget;
  w.lever = {0.8f, 0.5f};  // slot 0 (pelvis), joint 1
  return w;
}

float spring_accel(float y, float x, float v) { return y * y * x + 2 * y * v; }

}  // namespace

TEST(blend_window_rate_keeps_the_acceleration_budget) {
  const BlendWindow w = window_of(20.0f);  // [m/s^2]
  const int J = 2;
  const std::uint8_t skip[2] = {0, 0};
  std::vector<float> x(3 * (J + 1), 0.f), v(3 * (J + 1), 0.f);
  // No offset: the base window.
  CHECK(junction_rate(w, x.data(), v.data(), J, skip) == w.base_rate);
  // A small pose difference (1 mm at the root) stays within the budget at the base rate.
  x[3 * J] = 0.001f;
  CHECK(junction_rate(w, x.data(), v.data(), J, skip) == w.base_rate);
  // 0.1 rad at joint 1 (lever 0.5 m -> 5 cm) and 0.2 m/s of root velocity: a longer window that meets the budget exactly.
  x[3 * J] = 0;
  x[3 * 1 + 2] = 0.1f;
  v[3 * J] = 0.2f;
  const float y = junction_rate(w, x.data(), v.data(), J, skip);
  CHECK(y < w.base_rate && y > w.min_rate);
  CHECK(std::abs(spring_accel(y, 0.05f, 0.2f) - w.accel_budget) < 1e-3f * w.accel_budget);
  // A skipped slot does not count.
  const std::uint8_t skip1[2] = {0, 1};
  v[3 * J] = 0;
  CHECK(junction_rate(w, x.data(), v.data(), J, skip1) == w.base_rate);
  // A huge difference: the longest window, no slower.
  x[3 * 1 + 2] = 3.0f;
  CHECK(junction_rate(w, x.data(), v.data(), J, skip) == w.min_rate);
  // No budget (no library motion measured): the base window.
  CHECK(junction_rate(window_of(0), x.data(), v.data(), J, skip) == w.base_rate);
}

// Independent oracle: a finite difference of the quaternion exponential.
TEST(blend_window_offset_rate_turns_the_offset_at_the_asked_rate) {
  const rt::V3 offsets[] = {{0, 0, 0}, {0.02f, -0.01f, 0.03f}, {1.2f, 0.9f, -0.4f}, {0.1f, 2.6f, 0.5f}};
  const rt::V3 w{0.7f, -1.1f, 0.4f};  // [rad/s]
  const float h = 1e-3f;
  for (const rt::V3& x : offsets) {
    const rt::V3 d = offset_rate_for_turn(x, w);
    // exp(x + d h) exp(x)^-1 is the turn over h: w h.
    const rt::V3 turn = rt::log_q(rt::mul(rt::exp_q(x + d * h), rt::conj(rt::exp_q(x)))) * (1 / h);
    CHECK(rt::length(turn - w) < 0.02f * rt::length(w));
    // The old rate (d = w) is that wrong across a large offset.
    if (rt::length(x) > 1) {
      const rt::V3 naive = rt::log_q(rt::mul(rt::exp_q(x + w * h), rt::conj(rt::exp_q(x)))) * (1 / h);
      CHECK(rt::length(naive - w) > 0.2f * rt::length(w));
    }
  }
  // A turn about the offset's own axis passes through.
  const rt::V3 x{0.3f, 0.6f, -0.9f};
  const rt::V3 along = offset_rate_for_turn(x, x * 2.0f);
  CHECK(rt::length(along - x * 2.0f) < 1e-5f);
}
