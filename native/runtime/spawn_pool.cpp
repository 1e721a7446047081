#include "runtime/spawn_pool.h"

#include <algorithm>

#include "runtime/world.h"

namespace mp {

SpawnPool::SpawnPool(const World& w, bool goal) {
  if (goal) {
    // A goal crowd's world keeps a flow field per state anyway: list them.
    for (int c = 0; c < w.cell_count(); ++c) {
      if (w.effective(c) != CellType::Walkable) continue;
      for (int e = 0; e < static_cast<int>(w.patch(c).entries.size()); ++e) {
        const int s = w.state(c, e);
        if (w.live(c, e) && w.safe(s) && w.dist_goal(s) != World::kFar) list_.push_back(s);
      }
    }
    return;
  }
  // Safe tile states are live and on walkable cells (safety.h).
  world_ = &w;
  prefix_.assign(static_cast<size_t>(w.cell_count()) + 1, 0);
  for (int c = 0; c < w.cell_count(); ++c)
    prefix_[static_cast<size_t>(c) + 1] = prefix_[static_cast<size_t>(c)] + w.safe_in_cell(c);
}

std::int32_t SpawnPool::operator[](std::int64_t i) const {
  if (!world_) return list_[static_cast<size_t>(i)];
  const int c = static_cast<int>(std::upper_bound(prefix_.begin(), prefix_.end(), i) - prefix_.begin()) - 1;
  std::int64_t left = i - prefix_[static_cast<size_t>(c)];
  const Safety& safety = world_->safety();  // by (cell, entry): no state -> cell lookup per entry
  for (int e = 0;; ++e)
    if (safety.safe(c, e) && left-- == 0) return world_->state(c, e);
}

}  // namespace mp
