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

namespace mp {

class World;

class Safety {
 public:
  static constexpr std::int32_t kFar = std::numeric_limits<std::int32_t>::max();
  static constexpr int kPropReach = 8;
  static constexpr std::uint8_t kPropFar = 255;

  // Safe set, distances to safety and prop distances of `w` (its tables and
  // prop graph built); the goal distances are left as they were.
  void compute(const World& w);
  // The goal's flow field (goal: a present cell of w), or none for -1.
  void compute_goal(const World& w, int goal);

  bool safe(int s) const { return safe_[static_cast<size_t>(s)] != 0; }
  std::int32_t dist_safe(int s) const { return dist_safe_[static_cast<size_t>(s)]; }
  std::int32_t dist_goal(int s) const { return dist_goal_.empty() ? kFar : dist_goal_[static_cast<size_t>(s)]; }
  int safe_count() const { return safe_count_; }
  int safe_floor_count() const { return safe_floor_count_; }
  // Tile state s to layout prop i (s a tile state).
  int prop_distance(int i, int s) const { return prop_dist_[static_cast<size_t>(i)][static_cast<size_t>(s)]; }

 private:
  void compute_safe(const World& w);
  void compute_safe_floor(const World& w);
  void compute_dist_safe(const World& w);
  void compute_prop_distances(const World& w);

  std::vector<std::uint8_t> safe_;
  std::vector<std::int32_t> dist_safe_, dist_goal_;
  int safe_count_ = 0, safe_floor_count_ = 0;
  std::vector<std::vector<std::uint8_t>> prop_dist_;  // per layout prop, per tile state
};

}  // namespace mp
