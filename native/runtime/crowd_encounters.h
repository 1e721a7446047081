#pragma once
// Measurement of a Crowd's closeness (crowd.h), once per planned frame:
// the closest two characters ever were, pairs within the encounter radius
// (counted once per approach and per frame) and characters standing on
// forbidden cells.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "common/parallel.h"
#include "runtime/crowd_avoidance.h"
#include "runtime/crowd_params.h"
#include "runtime/world.h"

namespace mp {

// Per-frame work is split over threads only from this many characters on:
// below, handing work to the threads costs more than it saves.
constexpr int kThreadedMeasureCharacters = 16384;

// f(part, begin, end) on `parts` contiguous ranges of [0, n) (chunk_begin),
// on `pool` (null: in order on this thread); returns when all are done.
template <class F>
void for_ranges(ThreadPool* pool, int n, int parts, const F& f) {
  if (!pool || std::min(parts, n) <= 1) return f(0, 0, n);
  parallel_chunks(*pool, static_cast<size_t>(n), parts, [&](int part, size_t begin, size_t end) {
    f(part, static_cast<int>(begin), static_cast<int>(end));
  });
}

class EncounterMeter {
 public:
  explicit EncounterMeter(double radius) : radius_(radius) {}
  // Everybody's ground position this frame, characters x 2, to fill before measure().
  std::vector<double>& positions() { return pos_now_; }
  // One frame: pairs by where characters stand (positions()), forbidden
  // frames by where their segments are listed (avoidance.cell_of).
  // threads: rows of cells scanned in parallel on it, null = on this thread
  // (the result does not depend on it).
  void measure(const World& w, const Avoidance& avoidance, CrowdStats& stats, ThreadPool* threads = nullptr);
  // Forget who was close (a new approach counts again).
  void reset() { close_prev_.clear(); }
  // Bytes of the per-character arrays (Crowd::bytes_per_character).
  std::size_t held_bytes() const {
    std::size_t keys = close_prev_.capacity() + close_now_.capacity();
    for (const Found& f : found_) keys += f.keys.capacity();
    return keys * sizeof(std::uint64_t) +
           (pos_now_.capacity() + bucket_xy_.capacity()) * sizeof(double) +
           (bucket_.capacity() + cell_of_.capacity()) * sizeof(std::int32_t);
  }

 private:
  // What one range of rows found: closest squared distance, pairs within the radius.
  struct Found {
    double best = 0;
    std::int64_t close_pair_frames = 0;
    std::vector<std::uint64_t> keys;
  };
  void bucket_by_cell(const World& w, int characters);
  void scan_rows(const Layout& L, int j0, int j1, double r2, Found& found) const;

  double radius_;
  std::vector<std::uint64_t> close_prev_, close_now_;  // sorted pair keys (min << 32 | max)
  std::vector<double> pos_now_;
  std::vector<std::int32_t> bucket_begin_, bucket_;    // characters by the cell they stand in
  std::vector<std::int32_t> fill_, cell_of_;           // counting-sort scratch (kept: no allocation per frame)
  std::vector<double> bucket_xy_;                      // positions in bucket order (pairs read them in a row)
  std::vector<Found> found_;                           // per thread (kept: no allocation per frame)
};

}  // namespace mp
