#pragma once
// The floor half of a World (world.h): per cell its open-side mask, its
// neighbours and the table of tile connections it plays, tables shared
// between cells of one tile and mask (cached), and per tile the index of
// which exits lead into each entry (for walking the graph backwards).
//
// A side of a cell is open when the neighbour across it is present and uses
// the same tile; the cell plays only the connections valid for that mask
// (Connection::valid_masks), and the mask must be one the tile marks complete
// (Patch::complete_masks). Cells where props block connections get tables of
// their own without them.
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "library/layout.h"
#include "library/patch.h"

namespace mp {

// The connections of one tile usable under one open-side mask, indexed both
// ways: by the entry they start at and by the exit they end at.
struct TileTable {
  int patch = -1, mask = 0;
  std::vector<std::int32_t> out_begin, out_conn;  // entries + 1 offsets; connection indices
  std::vector<std::int32_t> in_begin, in_conn;    // exits + 1 offsets
  std::vector<std::int32_t> side_count;           // entries x 4: connections per entry leaving through each side
  // Parallel to out_conn: the exit's side and its partner entry (where the
  // connection leads, without chasing connection -> exit per move).
  std::vector<std::uint8_t> out_side;
  std::vector<std::int32_t> out_partner;
};

// Bit of side s in an open-side mask (0 for Side::Face).
inline int side_bit(Side s) { return s == Side::Face ? 0 : 1 << static_cast<int>(s); }

class TileTables {
 public:
  // The partner index of every patch of `lib` (which must outlive this).
  explicit TileTables(const Library& lib);

  // Masks, neighbours and tables for `layout` with cell types `effective`
  // (a cell is present unless Empty). Cells that cannot be served are
  // listed in `problems` (in words, one per cell) and get no table; returns
  // the number of present walkable cells.
  int build(const Layout& layout, const std::vector<CellType>& effective, std::vector<std::string>& problems);
  // Drop blocked connections: per cell (with a table) the sorted, unique
  // connection indices props block. Returns how many were dropped.
  int block(const Layout& layout, const std::map<int, std::vector<std::int32_t>>& blocked);

  int mask(int c) const { return masks_[static_cast<size_t>(c)]; }
  const TileTable& table(int c) const { return *tables_[static_cast<size_t>(c)]; }
  bool has_table(int c) const { return tables_[static_cast<size_t>(c)] != nullptr; }
  // Cell c's table before props blocked any of its connections.
  const TileTable& unblocked_table(int c) const {
    auto it = unblocked_.find(c);
    return it != unblocked_.end() ? *it->second : table(c);
  }
  // Cells x 4: the neighbour across each side, -1 outside.
  const std::int32_t* neighbours(int c) const { return &nb_[static_cast<size_t>(c) * 4]; }
  // Per patch, for every entry e: exits [partner_begin[e], partner_begin[e + 1]) of partner_exits lead into it.
  const std::vector<std::int32_t>& partner_begin(int patch) const { return partner_begin_[static_cast<size_t>(patch)]; }
  const std::vector<std::int32_t>& partner_exits(int patch) const { return partner_exits_[static_cast<size_t>(patch)]; }

 private:
  std::shared_ptr<const TileTable> table_for(int patch, int mask);
  std::shared_ptr<const TileTable> make_table(int patch, int mask, const std::vector<std::int32_t>* blocked) const;
  // Why cell c with open sides m cannot be served ("" when it can); sets its table when it can.
  std::string serve_cell(const Layout& layout, int c, int m);

  const Library* lib_;
  std::vector<std::uint8_t> masks_;
  std::vector<std::shared_ptr<const TileTable>> tables_;
  std::map<std::pair<int, int>, std::shared_ptr<const TileTable>> cache_;
  std::map<int, std::shared_ptr<const TileTable>> unblocked_;  // cells with blocked connections
  std::vector<std::vector<std::int32_t>> partner_begin_, partner_exits_;
  std::vector<std::int32_t> nb_;
};

}  // namespace mp
