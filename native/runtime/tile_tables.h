#pragma once
// The floor half of a World (world.h): per cell its open-side mask, its
// neighbours and the table of tile connections it plays, tables shared
// between cells of one tile and mask (cached), and per tile the index of
// which exits lead into each entry (for walking the graph backwards).
//
// A side of a cell is open when the neighbour across it is present and uses
// the same tile, or another floor patch whose portals on that side meet this
// one's (portal_join.h: a tile beside a transition tile); the cell plays only
// the connections valid for that mask (Connection::valid_masks) whose exit
// leads into an entry of the neighbour, and the mask must be one the tile
// marks complete (Patch::complete_masks). Cells where props block
// connections get tables of their own without them.
#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "library/layout.h"
#include "library/patch.h"
#include "runtime/portal_join.h"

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
  // Side s of cell c is open to a neighbour of another patch: how c's exits
  // there lead into it (out_join), and how the neighbour's lead into c
  // (in_join); nullptr when the side is closed or the neighbour is c's patch.
  const PortalJoin* out_join(int c, Side s) const { return join_at(side_join_, c, s); }
  const PortalJoin* in_join(int c, Side s) const { return join_at(feed_join_, c, s); }
  // Where exit x of cell c leads: the partner entry in the neighbour's patch
  // (its own partner when the neighbour plays c's patch), -1 nowhere.
  int exit_partner(const Layout& layout, int c, int x) const;
  // Whether some neighbour's exit leads into entry e of cell c (entries on a
  // side met by another patch may be left without one: nobody arrives there).
  bool fed(const Layout& layout, int c, int e) const;

 private:
  using TableKey = std::array<int, 6>;  // patch, mask, join id per side (-1 same patch or closed)
  std::shared_ptr<const TileTable> table_for(const TableKey& key);
  std::shared_ptr<const TileTable> make_table(const TableKey& key, const std::vector<std::int32_t>* blocked) const;
  TableKey key_of(int c, int patch, int mask) const;
  // Why cell c with open sides m cannot be served ("" when it can); sets its table when it can.
  std::string serve_cell(const Layout& layout, int c, int m);
  // Why a transition cell with open sides m lacks one of its two sides, in words.
  std::string transition_unmet(const Layout& layout, int c, int m) const;
  // Open-side mask of cell c; records the joins of its sides met by other patches.
  int open_sides(const Layout& layout, const std::vector<CellType>& effective, int c);
  int join_id(int from_patch, Side s, int to_patch);
  const PortalJoin* join_at(const std::vector<std::int32_t>& ids, int c, Side s) const {
    const std::int32_t id = ids[static_cast<size_t>(c) * 4 + static_cast<size_t>(s)];
    return id < 0 ? nullptr : joins_[static_cast<size_t>(id)].get();
  }

  const Library* lib_;
  std::vector<std::uint8_t> masks_;
  std::vector<std::shared_ptr<const TileTable>> tables_;
  std::map<TableKey, std::shared_ptr<const TileTable>> cache_;
  std::map<int, std::shared_ptr<const TileTable>> unblocked_;  // cells with blocked connections
  std::vector<std::vector<std::int32_t>> partner_begin_, partner_exits_;
  std::vector<std::int32_t> nb_;
  // Joins between different patches, made once per (patch, side, patch) and
  // shared by copies; per cell x 4 the join id of each side, -1 none.
  std::map<std::array<int, 3>, int> join_ids_;
  std::vector<std::shared_ptr<const PortalJoin>> joins_;
  std::vector<std::int32_t> side_join_, feed_join_;
};

}  // namespace mp
