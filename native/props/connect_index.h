#pragma once
// The spatial index connect_prop (connect.h) searches floor tile samples
// with: every root sample of every connection of one tile, binned on a grid
// over the tile (samples that stray outside it land in the border bins), with
// the root arc length from the connection's first sample. Building it reads
// every sample of the tile (3.2 M for the Bandai walk tile, ~0.4 s);
// searching it for one placement a few percent of them, so callers keep it
// in a ConnectCache (props/connect_cache.h) between calls.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "library/patch.h"

namespace mp::props {

class TileIndex {
 public:
  // Samples are searched up to this far outside their tile [m].
  static constexpr double kMargin = 0.3;
  static constexpr double kBin = 0.05;  // bin side [m]

  struct Rec {
    std::int32_t sample;  // Patch::samples index
    std::int32_t conn;    // connection index
    float yaw;            // the sample's heading, wrapped into (-pi, pi] [rad]
    float arc;            // root arc length from the connection's first sample [m]
    std::int32_t frame;   // the sample's LibraryMotion frame (read here, not in the patch's samples: the
                          // whole-body test of connect.h visits many records in no order)
  };

  explicit TileIndex(const Patch& tile);

  // f(rec, squared distance) for every sample within r of (x, y) (tile
  // frame) whose yaw is within max_turn of `heading` (records are sorted by
  // yaw inside each bin, so only that window is read) [m, rad].
  template <class F>
  void for_each_near(double x, double y, double r, double heading, double max_turn, F&& f) const {
    const int b0 = bin(x - r), b1 = bin(x + r), c0 = bin(y - r), c1 = bin(y + r);
    const double r2 = r * r;
    // The yaw window as up to two intervals inside (-pi, pi].
    constexpr double kPi = 3.14159265358979323846;
    double lo[2], hi[2];
    int windows = 1;
    if (max_turn >= kPi) {
      lo[0] = -kPi - 1;
      hi[0] = kPi + 1;
    } else {
      double a = heading - max_turn, b = heading + max_turn;
      while (a <= -kPi) { a += 2 * kPi; b += 2 * kPi; }
      while (a > kPi) { a -= 2 * kPi; b -= 2 * kPi; }
      lo[0] = a;
      hi[0] = std::min(b, kPi);
      if (b > kPi) {
        windows = 2;
        lo[1] = -kPi - 1;
        hi[1] = b - 2 * kPi;
      }
    }
    for (int v = c0; v <= c1; ++v)
      for (int u = b0; u <= b1; ++u) {
        const size_t b = static_cast<size_t>(v) * static_cast<size_t>(n_) + static_cast<size_t>(u);
        const Rec* first = recs_.data() + begin_[b];
        const Rec* last = recs_.data() + begin_[b + 1];
        if (first == last) continue;
        for (int w = 0; w < windows; ++w) {
          const Rec* a = std::lower_bound(first, last, lo[w], [](const Rec& rec, double t) { return rec.yaw < t; });
          for (const Rec* rec = a; rec != last && rec->yaw <= hi[w]; ++rec) {
            const size_t i = static_cast<size_t>(rec - recs_.data());
            const double dx = x - xy_[2 * i], dy = y - xy_[2 * i + 1];
            const double d2 = dx * dx + dy * dy;
            if (d2 <= r2) f(*rec, d2);
          }
        }
      }
  }

  // One bin: its minimum corner (tile frame), whether it is a border bin
  // (which also holds the samples beyond the grid), its samples' positions
  // and records, and the distinct connections with a sample in it.
  struct Bin {
    double x0, y0;
    std::int32_t index;  // its place among the index's bins (bin_begin)
    int row;             // its row of bins (y), 0 at the grid's low edge
    bool border;
    const float* xy;  // 2 per record
    const Rec* recs;
    std::int32_t first;  // index of its first record among all the index's
    std::int32_t count;
    const std::int32_t* conns;
    std::int32_t conn_count;
  };
  // f(bin) for every non-empty bin meeting [x0, x1] x [y0, y1].
  template <class F>
  void for_each_bin(double x0, double y0, double x1, double y1, F&& f) const {
    const int b0 = bin(x0), b1 = bin(x1), c0 = bin(y0), c1 = bin(y1);
    for (int v = c0; v <= c1; ++v)
      for (int u = b0; u <= b1; ++u) {
        const size_t b = static_cast<size_t>(v) * static_cast<size_t>(n_) + static_cast<size_t>(u);
        if (begin_[b] == begin_[b + 1]) continue;
        f(Bin{u * kBin - kMargin, v * kBin - kMargin, static_cast<std::int32_t>(b), v, u == 0 || v == 0 || u == n_ - 1 || v == n_ - 1,
              xy_.data() + 2 * static_cast<size_t>(begin_[b]), recs_.data() + begin_[b], begin_[b], begin_[b + 1] - begin_[b],
              conns_.data() + conn_begin_[b], conn_begin_[b + 1] - conn_begin_[b]});
      }
  }
  // Every bin's records, bin by bin: bin b holds [bin_begin(b), bin_begin(b + 1)).
  size_t bin_count() const { return begin_.size() - 1; }
  std::int32_t bin_begin(size_t b) const { return begin_[b]; }
  const Rec& record(size_t i) const { return recs_[i]; }
  size_t record_count() const { return recs_.size(); }
  // The distinct LibraryMotion frames the tile's samples play, ascending.
  const std::vector<std::int32_t>& frames() const { return frames_; }
  // f(rec) for every record playing LibraryMotion frame `frame`, in
  // (connection, sample) order (the bridge search over the library's motion
  // starts from the samples whose frame is like a patch portal's pose).
  template <class F>
  void for_each_playing(std::int32_t frame, F&& f) const {
    const auto it = std::lower_bound(frames_.begin(), frames_.end(), frame);
    if (it == frames_.end() || *it != frame) return;
    const size_t k = static_cast<size_t>(it - frames_.begin());
    for (std::int32_t i = frame_begin_[k]; i < frame_begin_[k + 1]; ++i)
      f(recs_[static_cast<size_t>(by_frame_[static_cast<size_t>(i)])]);
  }
  // Arc length from a record's sample to its connection's last sample.
  double arc_to_end(const Rec& r) const { return total_[static_cast<size_t>(r.conn)] - r.arc; }
  size_t bytes() const;

 private:
  void index_by_frame();
  int bin(double x) const {
    const int b = static_cast<int>(std::floor((x + kMargin) / kBin));
    return b < 0 ? 0 : b >= n_ ? n_ - 1 : b;
  }
  int n_ = 1;  // bins per axis
  std::vector<std::int32_t> begin_;       // per bin: first record
  std::vector<float> xy_;                 // per record: x, y (searched first, apart from the rest)
  std::vector<Rec> recs_;
  std::vector<std::int32_t> conn_begin_;  // per bin: first of its distinct connections in conns_
  std::vector<std::int32_t> conns_;
  std::vector<float> total_;              // per connection: arc length first -> last sample
  std::vector<std::int32_t> frames_;      // distinct frames played
  std::vector<std::int32_t> frame_begin_; // per distinct frame: first of its records in by_frame_
  std::vector<std::int32_t> by_frame_;    // record indexes sorted by (frame, connection, sample)
};

}  // namespace mp::props
