#pragma once
// The planning view of a layout: which connections each cell may play, and
// per (cell, entry) state whether a character there can keep walking on
// walkable cells forever, how far it is from walkable ground and from the
// goal. All distances count connections (= tiles crossed).
//
// A side of a cell is open when the neighbour across it is present (walkable
// or forbidden, or empty-but-still-occupied, see set_types) and uses the same
// tile. The cell plays only the connections valid for that open-side mask
// (Connection::valid_masks); the mask must be one the tile marks complete
// (Patch::complete_masks), so the world boundary is never crossed and every
// entry on an open side has a way out: there are no dead ends by construction.
#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <vector>

#include "library/patch.h"
#include "runtime/layout.h"

namespace mp {

// The connections of one tile usable under one open-side mask, indexed both
// ways: by the entry they start at and by the exit they end at.
struct TileTable {
  int patch = -1, mask = 0;
  std::vector<std::int32_t> out_begin, out_conn;  // entries + 1 offsets; connection indices
  std::vector<std::int32_t> in_begin, in_conn;    // exits + 1 offsets
  std::vector<std::int32_t> side_count;           // entries x 4: connections per entry leaving through each side
};

class World {
 public:
  static constexpr std::int32_t kFar = std::numeric_limits<std::int32_t>::max();

  // Validates the layout against the library and builds every table; throws
  // mp::Error naming the cells when a cell needs a mask the tile cannot serve.
  World(const Library& lib, Layout layout);

  const Library& library() const { return *lib_; }
  const Layout& layout() const { return layout_; }
  int cell_count() const { return layout_.width * layout_.height; }

  // The type characters plan with (requested type, but an emptied cell that
  // is still occupied stays present as forbidden until it is vacated).
  CellType effective(int c) const { return effective_[static_cast<size_t>(c)]; }
  CellType requested(int c) const { return layout_.cells[static_cast<size_t>(c)].type; }
  bool present(int c) const { return c >= 0 && effective(c) != CellType::Empty; }
  int mask(int c) const { return masks_[static_cast<size_t>(c)]; }
  const Patch& patch(int c) const { return lib_->patches[static_cast<size_t>(layout_.cells[static_cast<size_t>(c)].patch)]; }
  const TileTable& table(int c) const { return *tables_[static_cast<size_t>(c)]; }
  bool has_table(int c) const { return tables_[static_cast<size_t>(c)] != nullptr; }
  double cell_x(int c) const { return layout_.origin_x + (c % layout_.width) * cell_size_; }
  double cell_y(int c) const { return layout_.origin_y + (c / layout_.width) * cell_size_; }
  double cell_size() const { return cell_size_; }

  // Repaint: new cells (types and tiles, size cell_count) and which cells are
  // still occupied by a character (in them or committed to enter them): an
  // occupied cell painted empty stays present as forbidden until vacated.
  // Rebuilds masks, tables and distances. On error (a mask the library cannot
  // serve, no walkable cell, goal unreachable) throws and changes nothing.
  void set_cells(const std::vector<Cell>& cells, const std::vector<std::uint8_t>& occupied);
  // True when some emptied cell is only kept present because it is occupied.
  bool has_pending_empty() const { return pending_empty_ > 0; }

  // Goal cell for the "goal" behaviour, -1 for none. Throws when the goal is
  // not walkable or cannot be reached on walkable cells; nothing changes then.
  void set_goal(int cell);
  int goal() const { return goal_; }

  // States: (cell, entry of that cell's tile).
  int state(int c, int entry) const { return state_base_[static_cast<size_t>(c)] + entry; }
  int state_count() const { return state_base_.back(); }
  int state_cell(int s) const;
  // Entry side open: a neighbour can deliver a character here.
  bool live(int c, int entry) const;
  // From here a character can walk on walkable cells forever.
  bool safe(int s) const { return safe_[static_cast<size_t>(s)] != 0; }
  std::int32_t dist_safe(int s) const { return dist_safe_[static_cast<size_t>(s)]; }
  std::int32_t dist_goal(int s) const { return dist_goal_.empty() ? kFar : dist_goal_[static_cast<size_t>(s)]; }

  // Where connection k of cell c leads: the neighbouring cell and the partner
  // entry there (the state a character is in after playing k).
  int next_cell(int c, int k) const;
  int next_entry(int c, int k) const;

  int safe_state_count() const { return safe_count_; }

 private:
  void rebuild();
  std::shared_ptr<const TileTable> table_for(int patch, int mask);
  void compute_safe();
  void compute_dist_safe();
  void compute_dist_goal();
  template <class F> void for_each_predecessor(int c2, int e2, F&& f) const;

  const Library* lib_;
  Layout layout_;
  double cell_size_ = 0;
  std::vector<CellType> effective_;
  int pending_empty_ = 0;
  std::vector<std::uint8_t> masks_;
  std::vector<std::shared_ptr<const TileTable>> tables_;
  std::map<std::pair<int, int>, std::shared_ptr<const TileTable>> cache_;
  // per patch: for every entry the exits whose partner it is
  std::vector<std::vector<std::int32_t>> partner_begin_, partner_exits_;
  std::vector<std::int32_t> state_base_;
  std::vector<std::int32_t> nb_;  // cells x 4 neighbour across each side, -1 outside
  std::vector<std::uint8_t> safe_;
  std::vector<std::int32_t> dist_safe_, dist_goal_;
  int safe_count_ = 0;
  int goal_ = -1;
};

}  // namespace mp
