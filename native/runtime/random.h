#pragma once
// The crowd's own pseudo-random numbers, so the same seed gives bit-identical
// output on every platform and standard library (std::uniform_*_distribution
// differ between implementations). SplitMix64 (Steele, Lea & Flood 2014):
// 64-bit state, passes BigCrush, one multiply-xorshift chain per draw.
#include <cstdint>

namespace mp {

class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed = 0) : state_(seed) {}

  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }

  // Uniform integer in [0, n), n > 0 (Lemire's multiply-shift; the bias is
  // below 2^-32 for the n used here and identical on every platform).
  std::uint32_t below(std::uint32_t n) {
    return static_cast<std::uint32_t>(((next() >> 32) * static_cast<std::uint64_t>(n)) >> 32);
  }

  // Uniform double in [0, 1) from the top 53 bits.
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }

  // An independent stream for sub-task `k` (e.g. character k's spawn).
  static SplitMix64 stream(std::uint64_t seed, std::uint64_t k) {
    SplitMix64 g(seed ^ (0xD1B54A32D192ED03ull * (k + 1)));
    g.next();
    return g;
  }

 private:
  std::uint64_t state_;
};

}  // namespace mp
