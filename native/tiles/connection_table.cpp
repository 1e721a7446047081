#include "tiles/connection_table.h"

#include <algorithm>
#include <string>
#include <utility>

#include "common/error.h"

namespace mp {

ConnectionTable::ConnectionTable(std::vector<FoundConnection> base, int copies, int base_count, double size)
    : base_(std::move(base)), base_count_(base_count), size_(size) {
  require(copies == 1 || copies == 4, "connection table: 1 or 4 copies, not " + std::to_string(copies));
  const size_t n = base_.size();
  entry_.resize(n * static_cast<size_t>(copies));
  exit_.resize(entry_.size());
  for (size_t k = 0; k < n; ++k) {
    entry_[k] = base_[k].entry;
    exit_[k] = base_[k].exit;
  }
  if (copies == 1) return;
  // One check for all (require per connection would build its message
  // string each time: a heap block per connection).
  require(std::all_of(base_.begin(), base_.end(), [base_count](const FoundConnection& f) { return f.entry < base_count; }),
          "connection table: entry is already a copy");
  for (int r = 1; r < copies; ++r) {
    for (size_t k = 0; k < n; ++k) {
      const size_t c = static_cast<size_t>(r) * n + k;
      entry_[c] = symmetric_entry(base_[k].entry, r, base_count);
      exit_[c] = symmetric_exit(base_[k].exit, r, base_count);
    }
  }
}

FoundConnection ConnectionTable::connection(size_t c) const {
  const size_t n = base_.size();
  const int r = static_cast<int>(c / n);
  return r == 0 ? base_[c] : symmetric_copy(base_[c % n], r, base_count_, size_);
}

}  // namespace mp
