#include "props/connect_index.h"

#include <algorithm>
#include <cmath>
#include <tuple>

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
  index_by_frame();
}

void TileIndex::index_by_frame() {
  by_frame_.resize(recs_.size());
  for (size_t i = 0; i < recs_.size(); ++i) by_frame_[i] = static_cast<std::int32_t>(i);
  std::sort(by_frame_.begin(), by_frame_.end(), [&](std::int32_t p, std::int32_t q) {
    const Rec& a = recs_[static_cast<size_t>(p)];
    const Rec& b = recs_[static_cast<size_t>(q)];
    return std::tie(a.frame, a.conn, a.sample) < std::tie(b.frame, b.conn, b.sample);
  });
  // Every frame of frames_ has records, so frame k's end is frame k+1's begin.
  frame_begin_.assign(frames_.size() + 1, static_cast<std::int32_t>(by_frame_.size()));
  size_t i = 0;
  for (size_t k = 0; k < frames_.size(); ++k) {
    while (i < by_frame_.size() && recs_[static_cast<size_t>(by_frame_[i])].frame < frames_[k]) ++i;
    frame_begin_[k] = static_cast<std::int32_t>(i);
  }
}

size_t TileIndex::bytes() const {
  return (begin_.size() + conn_begin_.size() + conns_.size()) * 4 + recs_.size() * sizeof(Rec) + xy_.size() * 4 +
         total_.size() * 4 + frames_.size() * 4 +
         (frame_begin_.size() + by_frame_.size()) * 4;
}

}  // namespace mp::props
