#include "props/connect_index.h"

#include <algorithm>
#include <cmath>
#include <mutex>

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
        const double dx = r.x - p.x, dy = r.y - p.y;
        s += std::sqrt(dx * dx + dy * dy);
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
      const RootSample& r = tile.samples[static_cast<size_t>(c.first_sample + i)];
      recs_[static_cast<size_t>(fill[static_cast<size_t>(bin_of[at])]++)] = {c.first_sample + i,
                                                                               static_cast<std::int32_t>(k), r.x, r.y};
    }
  }
}

size_t TileIndex::bytes() const {
  return begin_.size() * 4 + recs_.size() * sizeof(Rec) + (base_.size() + first_.size()) * 4 + (arc_.size() + total_.size()) * 4;
}

namespace {

struct Key {
  const void* patch;
  const void* samples;
  const void* connections;
  size_t sample_count, connection_count;
  std::uint64_t hash;
  bool operator==(const Key& o) const {
    return patch == o.patch && samples == o.samples && connections == o.connections &&
           sample_count == o.sample_count && connection_count == o.connection_count && hash == o.hash;
  }
};

// FNV-1a over a stride of the samples and connections (and their sizes).
std::uint64_t fingerprint(const Patch& t) {
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&](const void* p, size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  };
  const size_t S = t.samples.size(), K = t.connections.size();
  mix(&S, sizeof S);
  mix(&K, sizeof K);
  mix(&t.size_x, sizeof t.size_x);
  for (size_t i = 0; i < S; i += 61) mix(&t.samples[i], sizeof(RootSample));
  if (S) mix(&t.samples[S - 1], sizeof(RootSample));
  for (size_t k = 0; k < K; k += 7) {
    const Connection& c = t.connections[k];
    mix(&c.first_sample, sizeof c.first_sample);
    mix(&c.sample_count, sizeof c.sample_count);
  }
  return h;
}

std::mutex cache_mutex;
std::vector<std::pair<Key, std::shared_ptr<const TileIndex>>>& cache() {
  static std::vector<std::pair<Key, std::shared_ptr<const TileIndex>>> c;
  return c;
}
constexpr size_t kCacheEntries = 2;  // tiles kept (a layout uses one or two; ~50 MB each for the Bandai walk)

}  // namespace

std::shared_ptr<const TileIndex> tile_index(const Patch& tile) {
  const Key key{&tile, tile.samples.data(), tile.connections.data(), tile.samples.size(), tile.connections.size(),
                fingerprint(tile)};
  {
    std::lock_guard<std::mutex> lock(cache_mutex);
    auto& c = cache();
    for (size_t i = 0; i < c.size(); ++i)
      if (c[i].first == key) {
        auto found = c[i].second;
        std::rotate(c.begin(), c.begin() + static_cast<long>(i), c.begin() + static_cast<long>(i) + 1);  // most recent first
        return found;
      }
  }
  auto built = std::make_shared<const TileIndex>(tile);
  std::lock_guard<std::mutex> lock(cache_mutex);
  auto& c = cache();
  c.insert(c.begin(), {key, built});
  if (c.size() > kCacheEntries) c.resize(kCacheEntries);
  return built;
}

void clear_tile_index_cache() {
  std::lock_guard<std::mutex> lock(cache_mutex);
  cache().clear();
}

}  // namespace mp::props
