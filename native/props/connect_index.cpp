#include "props/connect_index.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"

namespace mp::props {

TileIndex::TileIndex(const Patch& tile) {
  const double size = std::max(tile.size_x, tile.size_y);
  n_ = std::max(1, static_cast<int>(std::ceil((size + 2 * kMargin) / kBin)));
  const size_t bins = static_cast<size_t>(n_) * static_cast<size_t>(n_);
  const size_t K = tile.connections.size();
  const auto S = static_cast<std::int64_t>(tile.samples.size());
  base_.resize(K);
  first_.resize(K);
  total_.resize(K);
  std::int64_t count = 0;
  for (size_t k = 0; k < K; ++k) {
    const Connection& c = tile.connections[k];
    require(c.first_sample >= 0 && c.sample_count >= 0 && c.first_sample + static_cast<std::int64_t>(c.sample_count) <= S,
            "connect: tile '" + tile.name + "' connection " + std::to_string(k) + " has samples outside the patch");
    base_[k] = static_cast<std::int32_t>(count);
    first_[k] = c.first_sample;
    count += c.sample_count;
  }
  require(count < (std::int64_t{1} << 31), "connect: tile '" + tile.name + "' has too many samples");
  arc_.resize(static_cast<size_t>(count));
  std::vector<std::int32_t> bin_of(static_cast<size_t>(count));
  begin_.assign(bins + 1, 0);
  for (size_t k = 0; k < K; ++k) {
    const Connection& c = tile.connections[k];
    double s = 0;
    for (int i = 0; i < c.sample_count; ++i) {
      const RootSample& r = tile.samples[static_cast<size_t>(c.first_sample + i)];
      if (i > 0) {
        const RootSample& p = tile.samples[static_cast<size_t>(c.first_sample + i - 1)];
        s += std::hypot(static_cast<double>(r.x - p.x), static_cast<double>(r.y - p.y));
      }
      const size_t at = static_cast<size_t>(base_[k] + i);
      arc_[at] = static_cast<float>(s);
      const int b = bin(r.y) * n_ + bin(r.x);
      bin_of[at] = b;
      ++begin_[static_cast<size_t>(b) + 1];
    }
    total_[k] = static_cast<float>(s);
  }
  for (size_t b = 0; b < bins; ++b) begin_[b + 1] += begin_[b];
  std::vector<std::int32_t> fill(begin_.begin(), begin_.end() - 1);
  recs_.resize(static_cast<size_t>(count));
  for (size_t k = 0; k < K; ++k) {
    const Connection& c = tile.connections[k];
    for (int i = 0; i < c.sample_count; ++i) {
      const size_t at = static_cast<size_t>(base_[k] + i);
      recs_[static_cast<size_t>(fill[static_cast<size_t>(bin_of[at])]++)] = {c.first_sample + i,
                                                                               static_cast<std::int32_t>(k), arc_[at]};
    }
  }
}

}  // namespace mp::props
