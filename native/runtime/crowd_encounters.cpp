#include "runtime/crowd_encounters.h"

#include <algorithm>
#include <cmath>

namespace mp {

void EncounterMeter::bucket_by_cell(const World& w, int characters) {
  // Characters bucketed by the cell under them (clamped onto the grid);
  // buckets list characters in index order (counting sort), with their
  // positions copied alongside.
  const Layout& L = w.layout();
  const int n = w.cell_count();
  bucket_begin_.assign(static_cast<size_t>(n) + 1, 0);
  bucket_.resize(static_cast<size_t>(characters));
  bucket_xy_.resize(static_cast<size_t>(characters) * 2);
  cell_of_.resize(static_cast<size_t>(characters));
  for (int k = 0; k < characters; ++k) {
    const double fi = std::floor((pos_now_[static_cast<size_t>(2 * k)] - L.origin_x) / w.cell_size());
    const double fj = std::floor((pos_now_[static_cast<size_t>(2 * k + 1)] - L.origin_y) / w.cell_size());
    const int i = static_cast<int>(std::max(0.0, std::min(fi, L.width - 1.0)));
    const int j = static_cast<int>(std::max(0.0, std::min(fj, L.height - 1.0)));
    cell_of_[static_cast<size_t>(k)] = L.index(i, j);
    ++bucket_begin_[static_cast<size_t>(L.index(i, j)) + 1];
  }
  for (int c = 0; c < n; ++c) bucket_begin_[static_cast<size_t>(c) + 1] += bucket_begin_[static_cast<size_t>(c)];
  fill_.assign(bucket_begin_.begin(), bucket_begin_.end() - 1);
  for (int k = 0; k < characters; ++k) {
    const size_t slot = static_cast<size_t>(fill_[static_cast<size_t>(cell_of_[static_cast<size_t>(k)])]++);
    bucket_[slot] = k;
    bucket_xy_[2 * slot] = pos_now_[static_cast<size_t>(2 * k)];
    bucket_xy_[2 * slot + 1] = pos_now_[static_cast<size_t>(2 * k + 1)];
  }
}

void EncounterMeter::scan_rows(const Layout& L, int j0, int j1, double r2, Found& found) const {
  static const int fwd[4][2] = {{1, 0}, {-1, 1}, {0, 1}, {1, 1}};
  double best = found.best;
  // a, b: bucket slots (positions in bucket_xy_, characters in bucket_)
  auto pair = [&](std::int32_t a, std::int32_t b) {
    const double ax = bucket_xy_[static_cast<size_t>(2 * a)], ay = bucket_xy_[static_cast<size_t>(2 * a + 1)];
    const double bx = bucket_xy_[static_cast<size_t>(2 * b)], by = bucket_xy_[static_cast<size_t>(2 * b + 1)];
    const double d2 = (ax - bx) * (ax - bx) + (ay - by) * (ay - by);
    if (d2 < best) best = d2;
    if (d2 < r2) {
      ++found.close_pair_frames;
      const std::int32_t ka = bucket_[static_cast<size_t>(a)], kb = bucket_[static_cast<size_t>(b)];
      found.keys.push_back(static_cast<std::uint64_t>(std::min(ka, kb)) << 32 | static_cast<std::uint32_t>(std::max(ka, kb)));
    }
  };
  // Each cell against itself and its forward neighbours.
  const std::int32_t* begin = bucket_begin_.data();
  for (int cj = j0; cj < j1; ++cj)
    for (int ci = 0; ci < L.width; ++ci) {
      const int c = L.index(ci, cj);
      const std::int32_t b0 = begin[c], b1 = begin[c + 1];
      if (b0 == b1) continue;
      for (std::int32_t a = b0; a < b1; ++a)
        for (std::int32_t b = a + 1; b < b1; ++b) pair(a, b);
      for (const auto& d : fwd) {
        if (!L.inside(ci + d[0], cj + d[1])) continue;
        const int c2 = L.index(ci + d[0], cj + d[1]);
        for (std::int32_t q = begin[c2]; q < begin[c2 + 1]; ++q)
          for (std::int32_t a = b0; a < b1; ++a) pair(a, q);
      }
    }
  found.best = best;
}

void EncounterMeter::measure(const World& w, const Avoidance& avoidance, CrowdStats& stats, ThreadPool* threads) {
  const Layout& L = w.layout();
  const double r2 = radius_ * radius_;
  const int characters = static_cast<int>(pos_now_.size() / 2);
  // Pairs are found by where characters stand, not by the cell their
  // segment is listed in (a bridge or a prop patch reaches past that cell).
  // Exact for radii up to the cell size.
  bucket_by_cell(w, characters);
  // Forbidden frames by where segments are listed: one look per character
  // rather than per cell (a sum, so the order does not matter).
  std::int64_t forbidden = 0;
  for (int k = 0; k < characters; ++k) forbidden += w.effective(avoidance.cell_of(k)) == CellType::Forbidden;
  stats.forbidden_character_frames += forbidden;
  // Rows in ranges (one per thread); the closest distance is a minimum, the
  // counts sums and the pairs are sorted below: the same whatever the split.
  const int T = threads && characters >= kThreadedMeasureCharacters ? std::max(1, std::min(threads->threads(), L.height)) : 1;
  found_.resize(static_cast<size_t>(T));
  for (Found& f : found_) {
    f.best = stats.min_distance * stats.min_distance;
    f.close_pair_frames = 0;
    f.keys.clear();
  }
  for_ranges(threads, L.height, T, [&](int part, int j0, int j1) { scan_rows(L, j0, j1, r2, found_[static_cast<size_t>(part)]); });
  double best = stats.min_distance * stats.min_distance;
  close_now_.clear();
  for (const Found& f : found_) {
    best = std::min(best, f.best);
    stats.close_pair_frames += f.close_pair_frames;
    close_now_.insert(close_now_.end(), f.keys.begin(), f.keys.end());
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
