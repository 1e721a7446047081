#pragma once
// The spatial index connect_prop (connect.h) searches floor tile samples
// with: every root sample of every connection of one tile, binned on a grid
// over the tile (samples that stray outside it land in the border bins), with
// the root arc length from the connection's first sample. Built once per
// tile per call in one pass over the samples.
#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <vector>

#include "library/patch.h"

namespace mp::props {

class TileIndex {
 public:
  // Samples are searched up to this far outside their tile [m].
  static constexpr double kMargin = 0.3;
  static constexpr double kBin = 0.1;  // bin side [m]

  struct Rec {
    std::int32_t sample;  // Patch::samples index
    std::int32_t conn;    // connection index
    float x, y;           // the sample's position (tile frame) [m]
  };

  explicit TileIndex(const Patch& tile);

  // f(rec) for every sample whose bin meets [x0, x1] x [y0, y1] (tile frame):
  // a superset of the samples inside; the caller tests exactly.
  template <class F>
  void for_each_in(double x0, double y0, double x1, double y1, F&& f) const {
    const int b0 = bin(x0), b1 = bin(x1), c0 = bin(y0), c1 = bin(y1);
    for (int v = c0; v <= c1; ++v)
      for (int u = b0; u <= b1; ++u) {
        const size_t b = static_cast<size_t>(v) * static_cast<size_t>(n_) + static_cast<size_t>(u);
        for (std::int32_t i = begin_[b]; i < begin_[b + 1]; ++i) f(recs_[static_cast<size_t>(i)]);
      }
  }
  // Arc length from the connection's first sample to sample s of it.
  double arc_at(int conn, int s) const {
    return arc_[static_cast<size_t>(base_[static_cast<size_t>(conn)] + (s - first_[static_cast<size_t>(conn)]))];
  }
  // Arc length from sample s to the connection's last sample.
  double arc_to_end(int conn, int s) const { return total_[static_cast<size_t>(conn)] - arc_at(conn, s); }
  double arc_at(const Rec& r) const { return arc_at(r.conn, r.sample); }
  double arc_to_end(const Rec& r) const { return arc_to_end(r.conn, r.sample); }
  size_t bytes() const;

 private:
  int bin(double x) const {
    const int b = static_cast<int>(std::floor((x + kMargin) / kBin));
    return b < 0 ? 0 : b >= n_ ? n_ - 1 : b;
  }
  int n_ = 1;  // bins per axis
  std::vector<std::int32_t> begin_;
  std::vector<Rec> recs_;
  std::vector<std::int32_t> base_, first_;  // per connection: offset into arc_, first sample
  std::vector<float> arc_, total_;
};

// The index of a tile, shared between calls: building it reads every
// sample of the tile (3.2 M for the Bandai walk tile, ~100 ms), searching it
// for one placement a few percent of them. Kept in a small process-wide
// cache keyed by the tile's identity and a fingerprint of its contents
// (addresses and sizes of its arrays, a strided hash of its samples and
// connections), so moving a prop re-uses it; a tile edited in place under
// the same arrays and sizes must call clear_tile_index_cache(). Thread-safe.
std::shared_ptr<const TileIndex> tile_index(const Patch& tile);
void clear_tile_index_cache();

// Indexes for one call (each looked up once).
class TileIndexCache {
 public:
  explicit TileIndexCache(const Library& lib) : lib_(&lib) {}
  const TileIndex& get(int patch) {
    auto it = map_.find(patch);
    if (it == map_.end()) it = map_.emplace(patch, tile_index(lib_->patches[static_cast<size_t>(patch)])).first;
    return *it->second;
  }

 private:
  const Library* lib_;
  std::map<int, std::shared_ptr<const TileIndex>> map_;
};

}  // namespace mp::props
