#pragma once
// A cheap 64-bit content fingerprint for the connect step's caches (the tile
// index, the library frames' joint positions): keys hold the arrays' address
// and size plus this mix over a stride of their values, so an array edited
// in place, or a new one at a reused address, is not mistaken for the
// cached one. Not a cryptographic hash.
#include <cstdint>
#include <cstring>

namespace mp::props {

class Fingerprint {
 public:
  void mix(std::uint64_t v) {
    h_ ^= v + 0x9E3779B97F4A7C15ull + (h_ << 6) + (h_ >> 2);
    h_ *= 0xBF58476D1CE4E5B9ull;
  }
  static std::uint64_t bits(float f) {
    std::uint32_t u;
    std::memcpy(&u, &f, 4);
    return static_cast<std::uint64_t>(u);
  }
  std::uint64_t value() const { return h_; }

 private:
  std::uint64_t h_ = 0x9E3779B97F4A7C15ull;
};

}  // namespace mp::props
