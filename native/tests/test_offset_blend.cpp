// Offsets applied four joints at a time (runtime/offset_blend.h) must give
// the bits of the scalar formula the synthesis used before,
//   normalized(exp_q(offset) * source), kept in the previous hemisphere,
// for every offset size (tiny ones take exp_q's other branch), for listed
// joints in any order, with and without a previous pose; unlisted joints are
// not written. A double-precision quaternion product checks the formula.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <vector>

#include "check.h"
#include "motion/quatf.h"
#include "runtime/offset_blend.h"

using namespace mp;

namespace {

// The synthesis' per-joint expression before the vector path, as it was.
void reference(int j, const float* src, const float* off, const float* prev, float* out) {
  rt::Q4 q = rt::load_q(src + 4 * j);
  q = rt::normalized(rt::mul(rt::exp_q(rt::load_v(off + 3 * j)), q));
  if (prev) {
    const float* p = prev + 4 * j;
    if (q.w * p[0] + q.x * p[1] + q.y * p[2] + q.z * p[3] < 0) q = {-q.w, -q.x, -q.y, -q.z};
  }
  rt::store_q(q, out + 4 * j);
}

struct Frame {
  std::vector<float> src, off, prev;
};

Frame random_frame(std::mt19937& rng, int J) {
  std::normal_distribution<float> g(0.f, 1.f);
  std::uniform_real_distribution<float> mag(-9.f, 0.5f);  // offsets from 1e-9 to ~3 rad
  Frame f{std::vector<float>(4 * J), std::vector<float>(3 * (J + 1)), std::vector<float>(4 * J)};
  for (int j = 0; j < J; ++j) {
    for (int i = 0; i < 4; ++i) f.src[4 * j + i] = g(rng), f.prev[4 * j + i] = g(rng);
    rt::store_q(rt::normalized(rt::load_q(&f.src[4 * j])), &f.src[4 * j]);
    const float m = std::pow(10.f, mag(rng));
    const rt::V3 axis{g(rng), g(rng), g(rng)};
    rt::store_v(axis * (m / rt::length(axis)), &f.off[3 * j]);
  }
  return f;
}

}  // namespace

TEST(offset_blend_is_bit_identical_to_the_scalar_formula) {
  std::mt19937 rng(7);
  const int J = 23;
  long compared = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    Frame f = random_frame(rng, J);
    // Some frames all tiny (every group on the scalar branch), some exactly zero.
    if (trial % 50 == 1) std::fill(f.off.begin(), f.off.end(), 0.f);
    std::vector<std::int32_t> joints;
    for (int j = 0; j < J; ++j)
      if (j != 1 && j != 5) joints.push_back(j);  // a chain left out
    if (trial % 2) std::shuffle(joints.begin(), joints.end(), rng);
    const int count = static_cast<int>(joints.size()) - trial % 5;  // tails of 0..3 and a full group less
    for (const float* prev : {static_cast<const float*>(nullptr), static_cast<const float*>(f.prev.data())}) {
      std::vector<float> got(4 * J, 99.f), want(4 * J, 99.f);
      rt::blend_offsets(joints.data(), count, f.src.data(), f.off.data(), prev, got.data());
      for (int i = 0; i < count; ++i) reference(joints[i], f.src.data(), f.off.data(), prev, want.data());
      CHECK(std::memcmp(got.data(), want.data(), got.size() * sizeof(float)) == 0);  // unlisted stay 99
      ++compared;
    }
  }
  CHECK(compared == 4000);
}

TEST(offset_blend_turns_the_source_by_the_offset) {
  // Independent check of the formula in double: out = exp(off) * src.
  std::mt19937 rng(11);
  const int J = 9;
  Frame f = random_frame(rng, J);
  std::vector<std::int32_t> joints{0, 2, 3, 4, 6, 7, 8, 1};
  std::vector<float> out(4 * J);
  rt::blend_offsets(joints.data(), 8, f.src.data(), f.off.data(), nullptr, out.data());
  for (int j : joints) {
    const double x = f.off[3 * j], y = f.off[3 * j + 1], z = f.off[3 * j + 2];
    const double a = std::sqrt(x * x + y * y + z * z);
    const double s = a > 0 ? std::sin(0.5 * a) / a : 0.5;
    const double e[4] = {std::cos(0.5 * a), x * s, y * s, z * s};
    const float* q = &f.src[4 * j];
    const double w[4] = {e[0] * q[0] - e[1] * q[1] - e[2] * q[2] - e[3] * q[3],
                         e[0] * q[1] + e[1] * q[0] + e[2] * q[3] - e[3] * q[2],
                         e[0] * q[2] - e[1] * q[3] + e[2] * q[0] + e[3] * q[1],
                         e[0] * q[3] + e[1] * q[2] - e[2] * q[1] + e[3] * q[0]};
    for (int i = 0; i < 4; ++i) CHECK_NEAR(out[4 * j + i], w[i], 2e-6);
  }
}

TEST(keep_sources_is_the_source_in_the_previous_hemisphere) {
  std::mt19937 rng(5);
  const int J = 22;
  for (int trial = 0; trial < 200; ++trial) {
    const Frame f = random_frame(rng, J);
    std::vector<std::int32_t> joints;
    for (int j = 0; j < J; ++j)
      if (j % 7 != 3) joints.push_back(j);
    std::shuffle(joints.begin(), joints.end(), rng);
    const int count = static_cast<int>(joints.size()) - trial % 4;
    for (const float* prev : {static_cast<const float*>(nullptr), static_cast<const float*>(f.prev.data())}) {
      std::vector<float> got(4 * J, 99.f), want(4 * J, 99.f);
      rt::keep_sources(joints.data(), count, f.src.data(), prev, got.data());
      for (int i = 0; i < count; ++i) {
        const int j = joints[i];
        const float* q = &f.src[4 * j];
        const bool flip = prev && q[0] * prev[4 * j] + q[1] * prev[4 * j + 1] + q[2] * prev[4 * j + 2] +
                                          q[3] * prev[4 * j + 3] < 0;
        for (int c = 0; c < 4; ++c) want[4 * j + c] = flip ? -q[c] : q[c];
      }
      CHECK(std::memcmp(got.data(), want.data(), got.size() * sizeof(float)) == 0);
    }
  }
}
