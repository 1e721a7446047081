#pragma once
// The connections of one tile build: those found for the searched entries
// and, with symmetry, their three turned copies, numbered as
// add_symmetric_connections numbers them (copy r of connection k at
// r * n + k), without making the copies. Pruning, thinning and the build
// report read only each connection's entry, exit, cost and played frames
// (the same frames in every copy), so only the connections that survive
// pruning are turned, at assembly (docs/tiles.md, "Symmetric copies on
// demand"): the Bandai normal tile finds 270,879 connections, makes 1.08 M
// with the copies and keeps 58,044.
#include <cstddef>
#include <vector>

#include "tiles/connection_search.h"

namespace mp {

class ConnectionTable {
 public:
  // `copies` = 4 with symmetry (the base connections are those of entries
  // [0, base_count)), else 1.
  ConnectionTable(std::vector<FoundConnection> base, int copies, int base_count, double size);

  size_t size() const { return entry_.size(); }
  size_t base_size() const { return base_.size(); }
  int entry(size_t c) const { return entry_[c]; }
  int exit(size_t c) const { return exit_[c]; }
  double cost(size_t c) const { return base_[c % base_.size()].cost; }
  // The runs' source frames (first, count) of connection c: a copy plays
  // the frames of its base connection.
  const PlacedRuns& runs(size_t c) const { return base_[c % base_.size()].runs; }
  // Every connection's entry and exit, in connection order.
  const std::vector<int>& entries() const { return entry_; }
  const std::vector<int>& exits() const { return exit_; }
  // Connection c itself (a copy turned by symmetric_copy).
  FoundConnection connection(size_t c) const;

 private:
  std::vector<FoundConnection> base_;
  int base_count_ = 0;
  double size_ = 0;
  std::vector<int> entry_, exit_;
};

}  // namespace mp
