#include "props/connect_index.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <mutex>

#include "props/fingerprint.h"

#include "common/error.h"

namespace mp::props {

TileIndex::TileIndex(const Patch& tile) {
  const double size = std::max(tile.size_x, tile.size_y);
  n_ = std::max(1, static_cast<int>(std::ceil((size + 2 * kMargin) / kBin)));
  const size_t bins = static_cast<size_t>(n_) * static_cast<size_t>(n_);
  const size_t K = tile.connections.size();
  const auto S = static_cast<std::int64_t>(tile.samples.size());
  std::int64_t count = 0;
  for (size_t k = 0; k < K; ++k) {
    const Connection& c = tile.connections[k];
    require(c.first_sample >= 0 && c.sample_count >= 0 && c.first_sample + static_cast<std::int64_t>(c.sample_count) <= S,
            "connect: tile '" + tile.name + "' connection " + std::to_string(k) + " has samples outside the patch");
    count += c.sample_count;
  }
  require(count < (std::int64_t{1} << 31), "connect: tile '" + tile.name + "' has too many samples");
  total_.resize(K);
  std::vector<std::int32_t> bin_of(static_cast<size_t>(count));
  std::vector<float> arc(static_cast<size_t>(count));
  begin_.assign(bins + 1, 0);
  size_t at = 0;
  for (size_t k = 0; k < K; ++k) {
    const Connection& c = tile.connections[k];
    double s = 0;
    for (int i = 0; i < c.sample_count; ++i, ++at) {
      const RootSample& r = tile.samples[static_cast<size_t>(c.first_sample + i)];
      if (i > 0) {
        const RootSample& p = tile.samples[static_cast<size_t>(c.first_sample + i - 1)];
        const double dx = r.x - p.x, dy = r.y - p.y;
        s += std::sqrt(dx * dx + dy * dy);
      }
      arc[at] = static_cast<float>(s);
      const int b = bin(r.y) * n_ + bin(r.x);
      bin_of[at] = b;
      ++begin_[static_cast<size_t>(b) + 1];
    }
    total_[k] = static_cast<float>(s);
  }
  for (size_t b = 0; b < bins; ++b) begin_[b + 1] += begin_[b];
  std::vector<std::int32_t> fill(begin_.begin(), begin_.end() - 1);
  recs_.resize(static_cast<size_t>(count));
  xy_.resize(2 * static_cast<size_t>(count));
  at = 0;
  for (size_t k = 0; k < K; ++k) {
    const Connection& c = tile.connections[k];
    for (int i = 0; i < c.sample_count; ++i, ++at) {
      const RootSample& r = tile.samples[static_cast<size_t>(c.first_sample + i)];
      const auto to = static_cast<size_t>(fill[static_cast<size_t>(bin_of[at])]++);
      constexpr double kPi = 3.14159265358979323846;
      double yaw = r.yaw;
      if (yaw > kPi || yaw <= -kPi) yaw = std::remainder(yaw, 2 * kPi);
      if (yaw <= -kPi) yaw += 2 * kPi;
      recs_[to] = {c.first_sample + i, static_cast<std::int32_t>(k), static_cast<float>(yaw), arc[at], r.frame};
      xy_[2 * to] = r.x;
      xy_[2 * to + 1] = r.y;
    }
  }
  {
    std::int32_t top = -1;
    for (const Rec& r : recs_) top = std::max(top, r.frame);
    std::vector<char> seen(static_cast<size_t>(top + 1), 0);
    for (const Rec& r : recs_)
      if (r.frame >= 0) seen[static_cast<size_t>(r.frame)] = 1;
    for (std::int32_t f = 0; f <= top; ++f)
      if (seen[static_cast<size_t>(f)]) frames_.push_back(f);
  }
  // Distinct connections per bin (records of one bin are in connection
  // order here), then each bin's records sorted by yaw.
  conn_begin_.assign(bins + 1, 0);
  for (size_t b = 0; b < bins; ++b) {
    std::int32_t last = -1;
    for (std::int32_t i = begin_[b]; i < begin_[b + 1]; ++i)
      if (recs_[static_cast<size_t>(i)].conn != last) {
        last = recs_[static_cast<size_t>(i)].conn;
        conns_.push_back(last);
      }
    conn_begin_[b + 1] = static_cast<std::int32_t>(conns_.size());
  }
  std::vector<std::int32_t> order;
  std::vector<Rec> recs;
  std::vector<float> xy;
  for (size_t b = 0; b < bins; ++b) {
    const std::int32_t a = begin_[b], z = begin_[b + 1];
    if (z - a < 2) continue;
    order.resize(static_cast<size_t>(z - a));
    for (std::int32_t i = 0; i < z - a; ++i) order[static_cast<size_t>(i)] = a + i;
    std::stable_sort(order.begin(), order.end(), [&](std::int32_t p, std::int32_t q) {
      return recs_[static_cast<size_t>(p)].yaw < recs_[static_cast<size_t>(q)].yaw;
    });
    recs.resize(order.size());
    xy.resize(2 * order.size());
    for (size_t i = 0; i < order.size(); ++i) {
      const size_t from = static_cast<size_t>(order[i]);
      recs[i] = recs_[from];
      xy[2 * i] = xy_[2 * from];
      xy[2 * i + 1] = xy_[2 * from + 1];
    }
    std::copy(recs.begin(), recs.end(), recs_.begin() + a);
    std::copy(xy.begin(), xy.end(), xy_.begin() + 2 * a);
  }
}

size_t TileIndex::bytes() const {
  return (begin_.size() + conn_begin_.size() + conns_.size()) * 4 + recs_.size() * sizeof(Rec) + xy_.size() * 4 +
         total_.size() * 4 + frames_.size() * 4;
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

// A 64-bit mix over a stride of the samples and connections (and the sizes).
std::uint64_t fingerprint(const Patch& t) {
  Fingerprint fp;
  auto mix = [&](std::uint64_t v) { fp.mix(v); };
  auto bits = &Fingerprint::bits;
  const size_t S = t.samples.size(), K = t.connections.size();
  mix(S);
  mix(K);
  mix(bits(t.size_x));
  auto sample = [&](size_t i) {
    const RootSample& r = t.samples[i];
    mix(static_cast<std::uint64_t>(static_cast<std::uint32_t>(r.frame)) << 32 | bits(r.x));
    mix(bits(r.y) << 32 | bits(r.yaw));
  };
  for (size_t i = 0; i < S; i += 61) sample(i);
  if (S) sample(S - 1);
  for (size_t k = 0; k < K; k += 7)
    mix(static_cast<std::uint64_t>(static_cast<std::uint32_t>(t.connections[k].first_sample)) << 32 |
        static_cast<std::uint32_t>(t.connections[k].sample_count));
  return fp.value();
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
