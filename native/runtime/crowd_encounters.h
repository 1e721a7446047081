#pragma once
// Measurement of a Crowd's closeness (crowd.h), once per planned frame:
// the closest two characters ever were, pairs within the encounter radius
// (counted once per approach and per frame) and characters standing on
// forbidden cells.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "runtime/crowd_avoidance.h"
#include "runtime/crowd_params.h"
#include "runtime/world.h"

namespace mp {

class EncounterMeter {
 public:
  explicit EncounterMeter(double radius) : radius_(radius) {}
  // Everybody's ground position this frame, characters x 2, to fill before measure().
  std::vector<double>& positions() { return pos_now_; }
  // One frame: pairs by where characters stand (positions()), forbidden
  // frames by where their segments are listed (avoidance.in_cell).
  void measure(const World& w, const Avoidance& avoidance, CrowdStats& stats);
  // Forget who was close (a new approach counts again).
  void reset() { close_prev_.clear(); }
  // Bytes of the per-character arrays (Crowd::bytes_per_character).
  std::size_t held_bytes() const {
    return (close_prev_.capacity() + close_now_.capacity()) * sizeof(std::uint64_t) +
           (pos_now_.capacity() + bucket_xy_.capacity()) * sizeof(double) +
           (bucket_.capacity() + cell_of_.capacity()) * sizeof(std::int32_t);
  }

 private:
  void bucket_by_cell(const World& w, int characters);

  double radius_;
  std::vector<std::uint64_t> close_prev_, close_now_;  // sorted pair keys (min << 32 | max)
  std::vector<double> pos_now_;
  std::vector<std::int32_t> bucket_begin_, bucket_;    // characters by the cell they stand in
  std::vector<std::int32_t> fill_, cell_of_;           // counting-sort scratch (kept: no allocation per frame)
  std::vector<double> bucket_xy_;                      // positions in bucket order (pairs read them in a row)
};

}  // namespace mp
