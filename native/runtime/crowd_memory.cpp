// Crowd::bytes_per_character: what one more character costs, counted on the
// containers the crowd holds (the benchmark's memory column), so it follows
// the state when the state changes.
#include "runtime/crowd.h"

namespace mp {

std::size_t Crowd::bytes_per_character() const {
  if (chars_.empty()) return 0;
  std::size_t bytes = 0;
  for (size_t k = 0; k < chars_.size(); ++k) {
    const Character& c = chars_[k];
    bytes += sizeof(Character) + c.asked.capacity();
    if (k < blend_.size()) {
      const Blend& b = blend_[k];
      bytes += sizeof(Blend) + b.meter.held_bytes() +
               (b.prev.capacity() + b.prev2.capacity() + b.off_x.capacity() + b.off_v.capacity()) * sizeof(float);
    }
    if (k < window_.size()) bytes += sizeof(window_[k]) + window_[k].capacity() * sizeof(Segment);
  }
  // Arrays with one entry (or bit) per character.
  bytes += (close_prev_.capacity() + close_now_.capacity()) * sizeof(std::uint64_t) +
           pos_now_.capacity() * sizeof(double) + (prop_chars_.capacity() + bucket_.capacity()) * sizeof(std::int32_t);
  return bytes / chars_.size();
}

}  // namespace mp
