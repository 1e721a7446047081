#include "props/reach_classes.h"

#include <algorithm>
#include <cmath>

namespace mp::props {

int ReachClasses::class_of(double r) {
  if (!(r <= (kUnbounded - 1) * kStep)) return kUnbounded;  // (also NaN)
  int c = r <= 0 ? 0 : static_cast<int>(std::ceil(r / kStep));
  while (c > 0 && bound(c - 1) >= r) --c;  // rounding of r / kStep, either way
  while (c < kUnbounded && bound(c) < r) ++c;
  return c;
}

int ReachClasses::first_reaching(double nearest, double grown) {
  // bound(c) + grown grows with c (rounding is monotone), so the answer is
  // where it first reaches `nearest`; start at the estimate and step.
  int c = class_of(nearest - grown);
  while (c > 0 && !(bound(c - 1) + grown < nearest)) --c;
  while (c < kUnbounded && bound(c) + grown < nearest) ++c;
  return c;
}

ReachClasses::ReachClasses(const TileIndex& ix, const JointsAtHeights& heights)
    : class_of_frame_(heights.frames.size()), class_(ix.record_count()), top_(ix.bin_count(), -1) {
  for (size_t f = 0; f < class_of_frame_.size(); ++f)
    class_of_frame_[f] = static_cast<std::uint8_t>(class_of(heights.search_reach(static_cast<int>(f))));
}

void ReachClasses::prepare(const TileIndex::Bin& bin) {
  std::int16_t& top = top_[static_cast<size_t>(bin.index)];
  if (top >= 0) return;
  const auto F = static_cast<std::int32_t>(class_of_frame_.size());
  std::uint8_t* cls = class_.data() + bin.first;
  int most = 0;
  for (std::int32_t i = 0; i < bin.count; ++i) {
    const std::int32_t f = bin.recs[i].frame;
    cls[i] = f >= 0 && f < F ? class_of_frame_[static_cast<size_t>(f)] : kUnbounded;
    most = std::max(most, static_cast<int>(cls[i]));
  }
  top = static_cast<std::int16_t>(most);
}

}  // namespace mp::props
