#include "runtime/crowd_encounters.h"

#include <algorithm>
#include <cmath>

namespace mp {

void EncounterMeter::bucket_by_cell(const World& w, int characters) {
  // Characters bucketed by the cell under them (clamped onto the grid);
  // buckets list characters in index order (counting sort).
  const Layout& L = w.layout();
  const int n = w.cell_count();
  bucket_begin_.assign(static_cast<size_t>(n) + 1, 0);
  bucket_.resize(static_cast<size_t>(characters));
  auto cell_of = [&](int k) {
    const double fi = std::floor((pos_now_[static_cast<size_t>(2 * k)] - L.origin_x) / w.cell_size());
    const double fj = std::floor((pos_now_[static_cast<size_t>(2 * k + 1)] - L.origin_y) / w.cell_size());
    const int i = static_cast<int>(std::max(0.0, std::min(fi, L.width - 1.0)));
    const int j = static_cast<int>(std::max(0.0, std::min(fj, L.height - 1.0)));
    return L.index(i, j);
  };
  for (int k = 0; k < characters; ++k) ++bucket_begin_[static_cast<size_t>(cell_of(k)) + 1];
  for (int c = 0; c < n; ++c) bucket_begin_[static_cast<size_t>(c) + 1] += bucket_begin_[static_cast<size_t>(c)];
  std::vector<std::int32_t> fill(bucket_begin_.begin(), bucket_begin_.end() - 1);
  for (int k = 0; k < characters; ++k) bucket_[static_cast<size_t>(fill[static_cast<size_t>(cell_of(k))]++)] = k;
}

void EncounterMeter::measure(const World& w, const Avoidance& avoidance, CrowdStats& stats) {
  const Layout& L = w.layout();
  const double r2 = radius_ * radius_;
  const int characters = static_cast<int>(pos_now_.size() / 2);
  close_now_.clear();
  double best = stats.min_distance * stats.min_distance;
  static const int fwd[4][2] = {{1, 0}, {-1, 1}, {0, 1}, {1, 1}};
  auto pair = [&](int a, int b) {
    const double ax = pos_now_[static_cast<size_t>(2 * a)], ay = pos_now_[static_cast<size_t>(2 * a + 1)];
    const double bx = pos_now_[static_cast<size_t>(2 * b)], by = pos_now_[static_cast<size_t>(2 * b + 1)];
    const double d2 = (ax - bx) * (ax - bx) + (ay - by) * (ay - by);
    if (d2 < best) best = d2;
    if (d2 < r2) {
      ++stats.close_pair_frames;
      close_now_.push_back(static_cast<std::uint64_t>(std::min(a, b)) << 32 | static_cast<std::uint32_t>(std::max(a, b)));
    }
  };
  // Pairs are found by where characters stand, not by the cell their
  // segment is listed in (a bridge or a prop patch reaches past that cell):
  // each cell against itself and its forward neighbours. Exact for radii up
  // to the cell size.
  bucket_by_cell(w, characters);
  const int n = w.cell_count();
  for (int c = 0; c < n; ++c) {
    const auto& segs = avoidance.in_cell(c);
    if (!segs.empty() && w.effective(c) == CellType::Forbidden)
      stats.forbidden_character_frames += static_cast<std::int64_t>(segs.size());
    const std::int32_t b0 = bucket_begin_[static_cast<size_t>(c)], b1 = bucket_begin_[static_cast<size_t>(c) + 1];
    if (b0 == b1) continue;
    for (std::int32_t a = b0; a < b1; ++a)
      for (std::int32_t b = a + 1; b < b1; ++b) pair(bucket_[static_cast<size_t>(a)], bucket_[static_cast<size_t>(b)]);
    const int ci = c % L.width, cj = c / L.width;
    for (const auto& d : fwd) {
      if (!L.inside(ci + d[0], cj + d[1])) continue;
      const int c2 = L.index(ci + d[0], cj + d[1]);
      for (std::int32_t q = bucket_begin_[static_cast<size_t>(c2)]; q < bucket_begin_[static_cast<size_t>(c2) + 1]; ++q)
        for (std::int32_t a = b0; a < b1; ++a) pair(bucket_[static_cast<size_t>(a)], bucket_[static_cast<size_t>(q)]);
    }
  }
  stats.min_distance = std::sqrt(best);
  std::sort(close_now_.begin(), close_now_.end());
  size_t ip = 0;
  for (std::uint64_t key : close_now_) {
    while (ip < close_prev_.size() && close_prev_[ip] < key) ++ip;
    if (ip >= close_prev_.size() || close_prev_[ip] != key) ++stats.close_encounters;
  }
  std::swap(close_prev_, close_now_);
}

}  // namespace mp
