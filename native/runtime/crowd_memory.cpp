// Crowd::bytes_per_character: what one more character costs, counted on the
// containers the crowd holds (the benchmark's memory column), so it follows
// the state when the state changes.
#include "runtime/crowd.h"

namespace mp {

std::size_t Crowd::bytes_per_character() const {
  if (chars_.empty()) return 0;
  std::size_t bytes = 0;
  for (size_t k = 0; k < chars_.size(); ++k) {
    bytes += sizeof(Character) + chars_[k].asked.capacity();
    if (k < window_.size()) bytes += sizeof(window_[k]) + window_[k].capacity() * sizeof(Segment);
  }
  // The parts' arrays with one entry (or bit) per character.
  bytes += synth_->held_bytes() + encounters_.held_bytes() + avoidance_.held_bytes() + posed_.capacity() +
           plan_.held_bytes();
  return bytes / chars_.size();
}

}  // namespace mp
