#pragma once
// What a World (world.h) knows about each planning state beyond its moves:
// whether a character there can keep walking forever (safe), how many moves
// it is from safe ground and from the goal, and how many tile connections
// from a bridge into each prop. All computed from the World's graph.
//
// Safety never relies on a prop: the floor's safe set is computed on tile
// connections alone (a full seat must never strand anybody), and a prop
// state is safe when it reaches the safe floor.
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "runtime/row_pool.h"

namespace mp {

class World;

// Storage: the tile states' values are kept per cell as a row (one value per
// entry of its tile) in a pool that stores each distinct row once. Interior
// cells of a uniform grid all get the same rows, so a large grid stores few
// rows beyond one id per cell; cells near borders, holes, forbidden cells
// and props get the rows their neighbourhood gives them. The rows are
// computed on classes of cells (the same tile table, open sides and
// neighbours' rows give the same row), round by round, to the same fixed
// points the per-state definitions give. Prop states keep per-state values;
// the goal's flow field and the prop distances are per tile state (made
// only when a goal is set or the layout has props).
class Safety {
 public:
  static constexpr std::int32_t kFar = std::numeric_limits<std::int32_t>::max();
  static constexpr int kPropReach = 8;
  static constexpr std::uint8_t kPropFar = 255;

  // Safe set, distances to safety and prop distances of `w` (its tables and
  // prop graph built); the goal distances are left as they were. Throws
  // mp::Error when the tables would pass limits::kMaxWorldTableBytes.
  void compute(const World& w);
  // The goal's flow field (goal: a present cell of w), or none for -1.
  // Throws (and keeps the old field) when it would pass the byte limit.
  void compute_goal(const World& w, int goal);

  // Entry e of present cell c.
  bool safe(int c, int e) const { return safe_rows_.row(safe_row_[static_cast<size_t>(c)])[e] != 0; }
  std::int32_t dist_safe(int c, int e) const { return dist_rows_.row(dist_row_[static_cast<size_t>(c)])[e]; }
  int safe_in_cell(int c) const { return safe_row_safe_count_[static_cast<size_t>(safe_row_[static_cast<size_t>(c)])]; }
  // Prop state i (its id minus the tile state count).
  bool prop_safe(int i) const { return prop_safe_[static_cast<size_t>(i)] != 0; }
  std::int32_t prop_dist_safe(int i) const { return prop_dist_safe_[static_cast<size_t>(i)]; }
  std::int32_t dist_goal(int s) const { return dist_goal_.empty() ? kFar : dist_goal_[static_cast<size_t>(s)]; }
  int safe_count() const { return safe_count_; }
  int safe_floor_count() const { return safe_floor_count_; }
  // Tile state s to layout prop i (s a tile state).
  int prop_distance(int i, int s) const { return prop_dist_[static_cast<size_t>(i)][static_cast<size_t>(s)]; }
  // Bytes kept: row ids per cell, the distinct rows, per-state arrays.
  std::int64_t bytes() const;
  // Distinct safe rows and distance rows stored.
  int safe_row_count() const { return safe_rows_.row_count(); }
  int dist_row_count() const { return dist_rows_.row_count(); }

 private:
  void compute_safe_floor(const World& w);
  void compute_prop_safe(const World& w);
  void compute_dist_safe(const World& w);
  void compute_prop_dist_safe(const World& w);
  void compute_prop_distances(const World& w);
  // Throws when `more` bytes on top of what is kept pass the limit.
  void check_bytes(std::int64_t more, const char* what) const;

  RowPool<std::uint8_t> safe_rows_;
  RowPool<std::int32_t> dist_rows_;
  std::vector<std::int32_t> safe_row_, dist_row_;  // per cell, -1 for an empty cell
  std::vector<std::int32_t> safe_row_safe_count_;  // per safe row: its safe entries
  std::vector<std::uint8_t> prop_safe_;            // per prop state
  std::vector<std::int32_t> prop_dist_safe_, dist_goal_;
  int safe_count_ = 0, safe_floor_count_ = 0;
  std::vector<std::vector<std::uint8_t>> prop_dist_;  // per layout prop, per tile state
};

}  // namespace mp
