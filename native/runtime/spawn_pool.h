#pragma once
// The states a crowd draws its characters' starts from, in state order:
// every safe tile state of a world (that reaches the goal, for a goal
// crowd), or a given list. The safe states of a large world are counted
// per cell, not listed (a 500 x 500 grid of a 1,880-entry tile has 470
// million), and the i-th is found from the per-cell counts.
#include <cstdint>
#include <utility>
#include <vector>

namespace mp {

class World;

class SpawnPool {
 public:
  SpawnPool() = default;
  explicit SpawnPool(std::vector<std::int32_t> states) : list_(std::move(states)) {}
  // The safe tile states of w (with goal: those that reach the goal).
  SpawnPool(const World& w, bool goal);

  std::int64_t size() const { return world_ ? prefix_.back() : static_cast<std::int64_t>(list_.size()); }
  bool empty() const { return size() == 0; }
  // The i-th state, 0 <= i < size().
  std::int32_t operator[](std::int64_t i) const;

 private:
  const World* world_ = nullptr;       // counted per cell (no goal)
  std::vector<std::int64_t> prefix_;   // safe states before each cell; cells + 1
  std::vector<std::int32_t> list_;     // listed
};

}  // namespace mp
