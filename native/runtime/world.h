#pragma once
// The planning view of a layout: which moves each state offers and, per
// state, whether a character there can keep walking forever, how far it is
// from walkable ground and from the goal. All distances count moves
// (connections, bridges).
//
// States (prop_links.h draws the graph):
//   * tile states (cell, entry of its tile), ids [0, tile_state_count());
//   * prop states, after them: per prop slot and part, its entries (a
//     character about to play a patch connection) and its exits (a
//     character about to take a bridge out onto the floor).
// Moves: tile connections (implicit, from the shared per-tile tables),
// bridges in (tile state -> prop entry), patch connections (prop entry ->
// prop exit, or straight to the partner entry of the next part of a row when
// the exit is an inner face) and bridges out (prop exit -> tile state).
//
// A side of a cell is open when the neighbour across it is present (walkable
// or forbidden, or empty-but-still-occupied, see set_cells) and uses the same
// tile, or a floor patch whose portals there meet the cell's own (a tile and
// a transition tile built from it: tile_tables.h, portal_join.h; a move's
// partner entry then lies in the neighbour's patch). The cell plays only the connections valid for that open-side mask
// (Connection::valid_masks); the mask must be one the tile marks complete
// (Patch::complete_masks), so the world boundary is never crossed and every
// entry on an open side has a way out. Tile connections a prop blocks
// (PropLinks::blocked_*) are dropped from the cells' tables.
//
// Safety never relies on a prop: the floor's safe set is computed on tile
// connections alone (a full seat must never strand anybody), and a prop
// state is safe when it reaches the safe floor. A bridge in is offered only
// into a safe prop entry.
#include <algorithm>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "library/layout.h"
#include "library/patch.h"
#include "library/prop_links.h"
#include "runtime/moves.h"
#include "runtime/prop_slots.h"
#include "runtime/safety.h"
#include "runtime/tile_tables.h"

namespace mp {

// The World is composed of three parts, each in its own file: the floor's
// tile tables (tile_tables.h), the prop slots with their states and moves
// (prop_slots.h) and the safety of every state (safety.h); the World
// numbers the states, answers the graph queries and keeps the parts
// consistent on every change (all or nothing).

// Computes the links of one instance. The runtime never searches joining
// motions itself (that is offline work, native/props/connect.h): the caller
// hands the search in. The bindings pass props::connect_prop with the connect
// parameters; tests pass hand-made links. Needed only when a layout has props.
using PropConnector = std::function<PropLinks(const Library&, const Layout&, const PropInstance&)>;

class World {
 public:
  static constexpr std::int32_t kFar = Safety::kFar;

  // Validates the layout against the library and builds every table; throws
  // mp::Error naming the cells when a cell needs a mask the tile cannot serve.
  // Props are connected with `connect`; without one a layout with props
  // is refused (mp::Error naming the first prop).
  World(const Library& lib, Layout layout, const PropConnector& connect = nullptr);
  // Precomputed links, one per layout prop (same order); checked.
  World(const Library& lib, Layout layout, std::vector<PropLinks> links);

  const Library& library() const { return *lib_; }
  const Layout& layout() const { return layout_; }
  int cell_count() const { return layout_.width * layout_.height; }

  // The type characters plan with (requested type, but an emptied cell that
  // is still occupied stays present as forbidden until it is vacated).
  CellType effective(int c) const { return effective_[static_cast<size_t>(c)]; }
  CellType requested(int c) const { return layout_.cells[static_cast<size_t>(c)].type; }
  bool present(int c) const { return c >= 0 && effective(c) != CellType::Empty; }
  int mask(int c) const { return tiles_.mask(c); }
  const Patch& patch(int c) const { return lib_->patches[static_cast<size_t>(layout_.cells[static_cast<size_t>(c)].patch)]; }
  const TileTable& table(int c) const { return tiles_.table(c); }
  bool has_table(int c) const { return tiles_.has_table(c); }
  double cell_x(int c) const { return layout_.origin_x + (c % layout_.width) * cell_size_; }
  double cell_y(int c) const { return layout_.origin_y + (c / layout_.width) * cell_size_; }
  double cell_size() const { return cell_size_; }
  // The cell containing world point (x, y), -1 off the grid.
  int cell_at(double x, double y) const;

  // Repaint: new cells (types and tiles, size cell_count) and which cells are
  // still occupied by a character (in them or committed to enter them): an
  // occupied cell painted empty stays present as forbidden until vacated.
  // Rebuilds masks, tables and distances. On error (a mask the library cannot
  // serve, no walkable cell, goal unreachable) throws and changes nothing.
  // Prop links are kept (bridges whose cells no longer serve them go idle).
  void set_cells(const std::vector<Cell>& cells, const std::vector<std::uint8_t>& occupied);
  // True when some emptied cell is only kept present because it is occupied.
  bool has_pending_empty() const { return pending_empty_ > 0; }

  // Goal cell for the "goal" behaviour, -1 for none. Throws when the goal is
  // not walkable or cannot be reached on walkable cells; nothing changes then.
  void set_goal(int cell);
  int goal() const { return goal_; }

  // ---- props ---------------------------------------------------------------
  int prop_count() const { return static_cast<int>(layout_.props.size()); }
  int slot_count() const { return props_.slot_count(); }
  const PropSlot& slot(int s) const { return props_.slot(s); }
  int active_slot(int instance) const { return props_.active_slot(instance); }
  // Replace prop `instance` (new pose and links). keep_old: characters are
  // inside the old placement; it stays playable (retired) until drop_slot.
  // Throws (bad links, a layout that then has no safe state) and changes nothing.
  void replace_prop(int instance, const PropInstance& inst, PropLinks links, bool keep_old);
  // A retired slot nobody is inside any more: its states go.
  void drop_slot(int slot);
  // Tile connections currently blocked by props, and bridges that do not
  // serve the current layout (their cells are gone or closed).
  int blocked_connections() const { return blocked_count_; }
  int idle_bridges() const { return props_.idle_bridges(); }

  // ---- states ----------------------------------------------------------------
  int state(int c, int entry) const { return state_base_[static_cast<size_t>(c)] + entry; }
  int tile_state_count() const { return state_base_.back(); }
  int state_count() const { return state_total_; }
  bool is_prop_state(int s) const { return s >= tile_state_count(); }
  int state_cell(int s) const;  // tile states only
  // Bytes of the tables kept per state, per cell and per distinct safety
  // row (what the limit on a world's size counts; the connection tables are shared per tile).
  std::int64_t table_bytes() const;
  // Prop states: slot, part, portal index, and whether it is an exit.
  int prop_state_slot(int s) const { return props_.state_slot(s - tile_state_count()); }
  int prop_state_part(int s) const { return props_.state_part(s - tile_state_count()); }
  int prop_state_portal(int s) const { return props_.state_portal(s - tile_state_count()); }
  bool prop_state_is_exit(int s) const { return props_.state_is_exit(s - tile_state_count()); }
  int prop_entry_state(int slot, int part, int entry) const;
  int prop_exit_state(int slot, int part, int exit) const;
  // Entry side open and a neighbour can deliver a character here.
  bool live(int c, int entry) const;
  // From here a character can walk on walkable cells forever.
  bool safe(int s) const {
    if (s >= tile_state_count()) return safety_.prop_safe(s - tile_state_count());
    const int c = state_cell(s);
    return safety_.safe(c, s - state_base_[static_cast<size_t>(c)]);
  }
  std::int32_t dist_safe(int s) const {
    if (s >= tile_state_count()) return safety_.prop_dist_safe(s - tile_state_count());
    const int c = state_cell(s);
    return safety_.dist_safe(c, s - state_base_[static_cast<size_t>(c)]);
  }
  std::int32_t dist_goal(int s) const { return safety_.dist_goal(s); }
  // Safe states of cell c (0 when not present).
  int safe_in_cell(int c) const { return present(c) ? safety_.safe_in_cell(c) : 0; }
  int safe_state_count() const { return safety_.safe_count(); }
  int safe_floor_state_count() const { return safety_.safe_floor_count(); }
  // Tile connections from safe tile state s to the nearest start of a bridge
  // into layout prop i over safe tile states (0 = a bridge in starts here),
  // up to kPropReach; kPropFar beyond. What draws wandering characters to a prop.
  static constexpr int kPropReach = Safety::kPropReach;
  static constexpr std::uint8_t kPropFar = Safety::kPropFar;
  int prop_distance(int i, int s) const { return s < tile_state_count() ? safety_.prop_distance(i, s) : kPropFar; }

  // Where connection k of cell c leads: the neighbouring cell and the partner
  // entry there (the state a character is in after playing k); the entry is
  // -1 when the neighbour's patch has none for its exit.
  int next_cell(int c, int k) const;
  int next_entry(int c, int k) const;

  // Every move out of state s with the state it leads to (-1: nowhere, e.g.
  // a tile connection into a cell that is not present): f(const Move&, int to).
  // Order: tile connections (table order), then prop moves (link order).
  // With ignore_props, a tile state's moves include the connections props block
  // (the way out for somebody a moved prop left standing where none remains).
  template <class F> void for_each_move(int s, F&& f, bool ignore_props = false) const;
  // The state a move ends in (-1 when it leads nowhere now).
  int destination(const Move& m) const;
  // Its samples in the world frame.
  SampleSpan span(const Move& m) const;
  // Duration of a move in frames.
  int move_frames(const Move& m) const { return span(m).count; }
  // A patch connection's exit leads to part part +- 1 (an inner face): that part, else -1.
  int inner_next_part(int slot, int part, int exit) const;
  int part_count(int slot) const { return static_cast<int>(props_.slot(slot).links.parts.size()); }
  // Every (cell, entry) whose tile connections lead into (c2, e2): f(int c, int e), once per connection.
  template <class F> void for_each_predecessor(int c2, int e2, F&& f) const;

  // The parts (read-only).
  const TileTables& tiles() const { return tiles_; }
  const PropSlots& props() const { return props_; }
  const Safety& safety() const { return safety_; }

 private:
  void init_common();
  void rebuild();
  // Masks and tables of every cell; throws listing the cells the library cannot serve.
  void build_tables();

  const Library* lib_;
  Layout layout_;
  double cell_size_ = 0;
  std::vector<CellType> effective_;
  int pending_empty_ = 0;
  TileTables tiles_;
  std::vector<std::int32_t> state_base_;  // per cell: state id of its entry 0; cells + 1
  // state_cell's index: the cell holding state b << cell_shift_, per b.
  std::vector<std::int32_t> block_cell_;
  int cell_shift_ = 0;
  void index_state_cells();
  int state_total_ = 0;
  int goal_ = -1;
  PropSlots props_;
  int blocked_count_ = 0;
  Safety safety_;
};

template <class F>
void World::for_each_move(int s, F&& f, bool ignore_props) const {
  if (s < tile_state_count()) {
    const int c = state_cell(s);
    if (has_table(c)) {
      const int e = s - state_base_[static_cast<size_t>(c)];
      const TileTable& t = ignore_props ? tiles_.unblocked_table(c) : table(c);
      Move m;
      m.kind = SegKind::Tile;
      m.cell = c;
      m.patch = layout_.cells[static_cast<size_t>(c)].patch;
      const std::int32_t* nb = tiles_.neighbours(c);
      for (std::int32_t q = t.out_begin[static_cast<size_t>(e)]; q < t.out_begin[static_cast<size_t>(e) + 1]; ++q) {
        m.conn = t.out_conn[static_cast<size_t>(q)];
        const int c2 = nb[t.out_side[static_cast<size_t>(q)]];
        f(static_cast<const Move&>(m), present(c2) ? state(c2, t.out_partner[static_cast<size_t>(q)]) : -1);
      }
    }
  }
  const std::vector<PropEdge>& out = props_.out();
  const auto [q0, q1] = props_.out_range(s);
  for (std::int32_t q = q0; q < q1; ++q)
    f(static_cast<const Move&>(out[static_cast<size_t>(q)].move), static_cast<int>(out[static_cast<size_t>(q)].to));
}

template <class F>
void World::for_each_predecessor(int c2, int e2, F&& f) const {
  // The cell c on the entry's side delivers into (c2, e2) through the exits
  // whose partner is e2; every connection of c ending at such an exit leads here.
  const Patch& p2 = patch(c2);
  const Side side = p2.entries[static_cast<size_t>(e2)].side;
  const int c = layout_.neighbour(c2, side);
  if (!present(c) || !has_table(c)) return;
  const TileTable& t = table(c);
  const int p = layout_.cells[static_cast<size_t>(c)].patch;
  const Patch& patch_c = lib_->patches[static_cast<size_t>(p)];
  auto deliver = [&](int x) {
    for (std::int32_t q = t.in_begin[static_cast<size_t>(x)]; q < t.in_begin[static_cast<size_t>(x) + 1]; ++q)
      f(c, patch_c.connections[static_cast<size_t>(t.in_conn[static_cast<size_t>(q)])].entry);
  };
  if (p != layout_.cells[static_cast<size_t>(c2)].patch) {
    // Another patch: the exits the side's join leads into e2 (all on c's side facing c2).
    if (const PortalJoin* j = tiles_.in_join(c2, side))
      for (std::int32_t i = j->into_begin[static_cast<size_t>(e2)]; i < j->into_begin[static_cast<size_t>(e2) + 1]; ++i)
        deliver(j->into_exits[static_cast<size_t>(i)]);
    return;
  }
  const auto& pb = tiles_.partner_begin(p);
  const auto& px = tiles_.partner_exits(p);
  for (std::int32_t i = pb[static_cast<size_t>(e2)]; i < pb[static_cast<size_t>(e2) + 1]; ++i) {
    const int x = px[static_cast<size_t>(i)];
    if (patch_c.exits[static_cast<size_t>(x)].side != opposite(side)) continue;
    deliver(x);
  }
}

// Inline: planning asks for the cell of every state it looks at.
inline int World::state_cell(int s) const {
  const auto b = static_cast<size_t>(s) >> cell_shift_;
  int c = block_cell_[b];
  const int last = block_cell_[b + 1];  // the cell holding the next block's first state
  if (last - c <= 4) {
    while (state_base_[static_cast<size_t>(c) + 1] <= s) ++c;
    return c;
  }
  auto it = std::upper_bound(state_base_.begin() + c, state_base_.begin() + last + 1, s);
  return static_cast<int>(it - state_base_.begin()) - 1;
}

// Inline: avoidance asks for the spans of every neighbour's segment.
inline SampleSpan World::span(const Move& m) const {
  SampleSpan sp;
  if (m.kind == SegKind::Tile || m.kind == SegKind::Patch) {
    const Patch& p = lib_->patches[static_cast<size_t>(m.patch)];
    const Connection& cn = p.connections[static_cast<size_t>(m.conn)];
    sp.samples = p.samples.data() + cn.first_sample;
    sp.count = cn.sample_count;
    if (m.kind == SegKind::Tile) {
      sp.ox = cell_x(m.cell);
      sp.oy = cell_y(m.cell);
    } else {
      const PlacedPart& pp = props_.slot(m.slot).links.parts[static_cast<size_t>(m.part)];
      sp.ox = pp.x;
      sp.oy = pp.y;
      sp.rot = static_cast<float>(pp.yaw);
      sp.cos_rot = static_cast<float>(std::cos(pp.yaw));
      sp.sin_rot = static_cast<float>(std::sin(pp.yaw));
    }
  } else {
    const Bridge& b = props_.slot(m.slot).links.bridges[static_cast<size_t>(m.conn)];
    sp.samples = b.samples.data();
    sp.count = static_cast<std::int32_t>(b.samples.size());
  }
  return sp;
}

}  // namespace mp
