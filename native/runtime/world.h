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
// tile. The cell plays only the connections valid for that open-side mask
// (Connection::valid_masks); the mask must be one the tile marks complete
// (Patch::complete_masks), so the world boundary is never crossed and every
// entry on an open side has a way out. Tile connections a prop blocks
// (PropLinks::blocked_*) are dropped from the cells' tables.
//
// Safety never relies on a prop: the floor's safe set is computed on tile
// connections alone (a full seat must never strand anybody), and a prop
// state is safe when it reaches the safe floor. A bridge in is offered only
// into a safe prop entry.
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "library/layout.h"
#include "library/patch.h"
#include "library/prop_links.h"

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

// What a character plays next.
enum class SegKind : std::uint8_t { Tile = 0, BridgeIn = 1, Patch = 2, BridgeOut = 3 };
const char* seg_kind_name(SegKind k);

struct Move {
  SegKind kind = SegKind::Tile;
  std::int32_t cell = -1;   // Tile: its cell; bridges: Bridge::cell; Patch: the cell under the part's centre
  std::int32_t patch = -1;  // Tile, Patch: library patch of the connection; bridges: -1
  std::int32_t conn = -1;   // Tile, Patch: connection index in that patch; bridges: index in the slot's bridges
  std::int32_t slot = -1, part = -1;  // prop moves: World slot and part
};

// A move's root samples placed in the world:
// world (x, y) = (ox, oy) + R(rot) (sample x, y), world yaw = sample yaw + rot.
struct SampleSpan {
  const RootSample* samples = nullptr;
  std::int32_t count = 0;
  double ox = 0, oy = 0;
  float cos_rot = 1, sin_rot = 0, rot = 0;
  void world(const RootSample& s, double& x, double& y) const {
    x = ox + (cos_rot * s.x - sin_rot * s.y);
    y = oy + (sin_rot * s.x + cos_rot * s.y);
  }
};

// One prop as the world holds it. Layout prop i lives in slot
// active_slot(i); move_prop makes a new slot and, when characters are still
// inside, keeps the old one "retired" (no bridge in, the rest playable)
// until they have left; then it is "dead" (no states). Slots are never
// renumbered, so a character's Move stays valid.
struct PropSlot {
  int instance = -1;
  bool retired = false, dead = false;
  PropInstance inst;
  PropLinks links;
  std::vector<std::int32_t> part_cell;  // cell under each part's centre (-1 off the grid)
  std::vector<std::int32_t> entry_base, exit_base;  // per part: state id of entry / exit 0 (current build)
};

// Computes the links of one instance. The runtime never searches joining
// motions itself (that is offline work, native/props/connect.h): the caller
// hands the search in. The bindings pass props::connect_prop with the connect
// parameters; tests pass hand-made links. Needed only when a layout has props.
using PropConnector = std::function<PropLinks(const Library&, const Layout&, const PropInstance&)>;

class World {
 public:
  static constexpr std::int32_t kFar = std::numeric_limits<std::int32_t>::max();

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
  int mask(int c) const { return masks_[static_cast<size_t>(c)]; }
  const Patch& patch(int c) const { return lib_->patches[static_cast<size_t>(layout_.cells[static_cast<size_t>(c)].patch)]; }
  const TileTable& table(int c) const { return *tables_[static_cast<size_t>(c)]; }
  bool has_table(int c) const { return tables_[static_cast<size_t>(c)] != nullptr; }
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
  int slot_count() const { return static_cast<int>(slots_.size()); }
  const PropSlot& slot(int s) const { return slots_[static_cast<size_t>(s)]; }
  int active_slot(int instance) const { return active_[static_cast<size_t>(instance)]; }
  // Replace prop `instance` (new pose and links). keep_old: characters are
  // inside the old placement; it stays playable (retired) until drop_slot.
  // Throws (bad links, a layout that then has no safe state) and changes nothing.
  void replace_prop(int instance, const PropInstance& inst, PropLinks links, bool keep_old);
  // A retired slot nobody is inside any more: its states go.
  void drop_slot(int slot);
  // Tile connections currently blocked by props, and bridges that do not
  // serve the current layout (their cells are gone or closed).
  int blocked_connections() const { return blocked_count_; }
  int idle_bridges() const { return idle_bridges_; }

  // ---- states ----------------------------------------------------------------
  int state(int c, int entry) const { return state_base_[static_cast<size_t>(c)] + entry; }
  int tile_state_count() const { return state_base_.back(); }
  int state_count() const { return state_total_; }
  bool is_prop_state(int s) const { return s >= tile_state_count(); }
  int state_cell(int s) const;  // tile states only
  // Prop states: slot, part, portal index, and whether it is an exit.
  int prop_state_slot(int s) const { return pslot_[static_cast<size_t>(s - tile_state_count())]; }
  int prop_state_part(int s) const { return ppart_[static_cast<size_t>(s - tile_state_count())]; }
  int prop_state_portal(int s) const { return pportal_[static_cast<size_t>(s - tile_state_count())]; }
  bool prop_state_is_exit(int s) const { return pexit_[static_cast<size_t>(s - tile_state_count())] != 0; }
  int prop_entry_state(int slot, int part, int entry) const;
  int prop_exit_state(int slot, int part, int exit) const;
  // Entry side open: a neighbour can deliver a character here.
  bool live(int c, int entry) const;
  // From here a character can walk on walkable cells forever.
  bool safe(int s) const { return safe_[static_cast<size_t>(s)] != 0; }
  std::int32_t dist_safe(int s) const { return dist_safe_[static_cast<size_t>(s)]; }
  std::int32_t dist_goal(int s) const { return dist_goal_.empty() ? kFar : dist_goal_[static_cast<size_t>(s)]; }
  int safe_state_count() const { return safe_count_; }
  int safe_floor_state_count() const { return safe_floor_count_; }
  // Tile connections from safe tile state s to the nearest start of a bridge
  // into layout prop i over safe tile states (0 = a bridge in starts here),
  // up to kPropReach; kPropFar beyond. What draws wandering characters to a prop.
  static constexpr int kPropReach = 8;
  static constexpr std::uint8_t kPropFar = 255;
  int prop_distance(int i, int s) const {
    return s < tile_state_count() ? prop_dist_[static_cast<size_t>(i)][static_cast<size_t>(s)] : kPropFar;
  }

  // Where connection k of cell c leads: the neighbouring cell and the partner
  // entry there (the state a character is in after playing k).
  int next_cell(int c, int k) const;
  int next_entry(int c, int k) const;

  // Every move out of state s with the state it leads to (-1: nowhere, e.g.
  // a tile connection into a cell that is not present): f(const Move&, int to).
  // Order: tile connections (table order), then prop moves (link order).
  template <class F> void for_each_move(int s, F&& f) const;
  // The state a move ends in (-1 when it leads nowhere now).
  int destination(const Move& m) const;
  // Its samples in the world frame.
  SampleSpan span(const Move& m) const;
  // Duration of a move in frames.
  int move_frames(const Move& m) const { return span(m).count; }
  // A patch connection's exit leads to part part +- 1 (an inner face): that part, else -1.
  int inner_next_part(int slot, int part, int exit) const;
  int part_count(int slot) const { return static_cast<int>(slots_[static_cast<size_t>(slot)].links.parts.size()); }

 private:
  struct PropEdge {
    Move move;
    std::int32_t to = -1;
  };
  void init_common();
  void add_slot(int instance, const PropInstance& inst, PropLinks links);
  void check_links(const PropInstance& inst, const PropLinks& links) const;
  void rebuild();
  void build_prop_graph();
  std::shared_ptr<const TileTable> table_for(int patch, int mask);
  std::shared_ptr<const TileTable> make_table(int patch, int mask, const std::vector<std::int32_t>* blocked) const;
  void compute_safe();
  void compute_dist_safe();
  void compute_dist_goal();
  void compute_prop_distances();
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
  int state_total_ = 0;
  std::vector<std::int32_t> nb_;  // cells x 4 neighbour across each side, -1 outside
  std::vector<std::uint8_t> safe_;
  std::vector<std::int32_t> dist_safe_, dist_goal_;
  int safe_count_ = 0, safe_floor_count_ = 0;
  int goal_ = -1;
  // props
  std::vector<PropSlot> slots_;
  std::vector<std::int32_t> active_;                 // layout prop -> slot
  std::vector<std::int32_t> pslot_, ppart_, pportal_;  // per prop state
  std::vector<std::uint8_t> pexit_;
  std::vector<std::int32_t> xout_begin_;             // state_count + 1
  std::vector<PropEdge> xout_;
  std::vector<std::int32_t> xin_begin_, xin_;         // sources of the prop edges into each state
  int blocked_count_ = 0, idle_bridges_ = 0;
  std::vector<std::vector<std::uint8_t>> prop_dist_;  // per layout prop, per tile state
};

template <class F>
void World::for_each_move(int s, F&& f) const {
  if (s < tile_state_count()) {
    const int c = state_cell(s);
    if (has_table(c)) {
      const int e = s - state_base_[static_cast<size_t>(c)];
      const TileTable& t = table(c);
      Move m;
      m.kind = SegKind::Tile;
      m.cell = c;
      m.patch = layout_.cells[static_cast<size_t>(c)].patch;
      const std::int32_t* nb = &nb_[static_cast<size_t>(c) * 4];
      for (std::int32_t q = t.out_begin[static_cast<size_t>(e)]; q < t.out_begin[static_cast<size_t>(e) + 1]; ++q) {
        m.conn = t.out_conn[static_cast<size_t>(q)];
        const int c2 = nb[t.out_side[static_cast<size_t>(q)]];
        f(static_cast<const Move&>(m), present(c2) ? state(c2, t.out_partner[static_cast<size_t>(q)]) : -1);
      }
    }
  }
  for (std::int32_t q = xout_begin_[static_cast<size_t>(s)]; q < xout_begin_[static_cast<size_t>(s) + 1]; ++q)
    f(static_cast<const Move&>(xout_[static_cast<size_t>(q)].move), static_cast<int>(xout_[static_cast<size_t>(q)].to));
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
      const PlacedPart& pp = slots_[static_cast<size_t>(m.slot)].links.parts[static_cast<size_t>(m.part)];
      sp.ox = pp.x;
      sp.oy = pp.y;
      sp.rot = static_cast<float>(pp.yaw);
      sp.cos_rot = static_cast<float>(std::cos(pp.yaw));
      sp.sin_rot = static_cast<float>(std::sin(pp.yaw));
    }
  } else {
    const Bridge& b = slots_[static_cast<size_t>(m.slot)].links.bridges[static_cast<size_t>(m.conn)];
    sp.samples = b.samples.data();
    sp.count = static_cast<std::int32_t>(b.samples.size());
  }
  return sp;
}

}  // namespace mp
