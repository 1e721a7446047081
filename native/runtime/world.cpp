#include "runtime/world.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "common/error.h"

namespace mp {

namespace {

std::string cell_name(const Layout& l, int c) {
  return "(" + std::to_string(c % l.width) + ", " + std::to_string(c / l.width) + ")";
}

}  // namespace

const char* seg_kind_name(SegKind k) {
  switch (k) {
    case SegKind::Tile: return "tile";
    case SegKind::BridgeIn: return "bridge in";
    case SegKind::Patch: return "patch";
    case SegKind::BridgeOut: return "bridge out";
  }
  return "?";
}

World::World(const Library& lib, Layout layout, const PropConnector& connect)
    : lib_(&lib), layout_(std::move(layout)), tiles_(lib) {
  init_common();
  for (int i = 0; i < prop_count(); ++i) {
    const PropInstance& inst = layout_.props[static_cast<size_t>(i)];
    if (!connect)
      fail("world: layout prop '" + inst.name + "' needs a prop connector to join it to the floor (the runtime "
           "does not search joining motions: pass props::connect_prop, as the bindings do, or the links)");
    props_.add(lib, layout_, i, inst, connect(lib, layout_, inst));
  }
  rebuild();
}

World::World(const Library& lib, Layout layout, std::vector<PropLinks> links)
    : lib_(&lib), layout_(std::move(layout)), tiles_(lib) {
  init_common();
  require(links.size() == layout_.props.size(), "world: " + std::to_string(links.size()) + " prop links for " +
                                                    std::to_string(layout_.props.size()) + " layout props");
  for (int i = 0; i < prop_count(); ++i)
    props_.add(lib, layout_, i, layout_.props[static_cast<size_t>(i)], std::move(links[static_cast<size_t>(i)]));
  rebuild();
}

void World::init_common() {
  const Library& lib = *lib_;
  layout_.validate(lib);
  for (const Cell& cell : layout_.cells)
    if (cell.type != CellType::Empty) {
      cell_size_ = lib.patches[static_cast<size_t>(cell.patch)].size_x;
      break;
    }
  layout_.cell_size = cell_size_;
  effective_.resize(layout_.cells.size());
  for (size_t c = 0; c < layout_.cells.size(); ++c) effective_[c] = layout_.cells[c].type;
  props_.reset(prop_count());
}

int World::cell_at(double x, double y) const {
  const double fi = std::floor((x - layout_.origin_x) / cell_size_), fj = std::floor((y - layout_.origin_y) / cell_size_);
  if (!(fi >= 0 && fj >= 0 && fi < layout_.width && fj < layout_.height)) return -1;
  return layout_.index(static_cast<int>(fi), static_cast<int>(fj));
}

void World::replace_prop(int instance, const PropInstance& inst, PropLinks links, bool keep_old) {
  require(instance >= 0 && instance < prop_count(), "move_prop: prop index " + std::to_string(instance) +
                                                         " out of range (the layout has " + std::to_string(prop_count()) + ")");
  validate_prop(*lib_, inst);
  for (int i = 0; i < prop_count(); ++i)
    require(i == instance || layout_.props[static_cast<size_t>(i)].name != inst.name,
            "move_prop: another prop is named '" + inst.name + "'");
  World next = *this;
  next.layout_.props[static_cast<size_t>(instance)] = inst;
  next.props_.retire(active_slot(instance), keep_old);
  next.props_.add(*lib_, next.layout_, instance, inst, std::move(links));
  check_state_count(*lib_, next.layout_);  // before rebuild allocates the state tables
  next.rebuild();
  if (goal_ >= 0) {
    next.goal_ = -1;
    next.set_goal(goal_);
  }
  *this = std::move(next);
}

void World::drop_slot(int s) {
  require(s >= 0 && s < slot_count() && slot(s).retired, "drop_slot: not a retired prop slot");
  World next = *this;
  next.props_.kill(s);  // links stay: this step's synthesis may still read them
  next.rebuild();
  *this = std::move(next);
}

void World::index_state_cells() {
  // Blocks of 2^shift states, shift from the fewest entries of a present
  // cell, so a block spans a couple of cells (plus any empty ones between).
  int fewest = std::numeric_limits<int>::max();
  for (int c = 0; c < cell_count(); ++c) {
    const int n = state_base_[static_cast<size_t>(c) + 1] - state_base_[static_cast<size_t>(c)];
    if (n > 0) fewest = std::min(fewest, n);
  }
  cell_shift_ = 0;
  while (fewest != std::numeric_limits<int>::max() && (2 << cell_shift_) <= fewest) ++cell_shift_;
  const int T = tile_state_count();
  const size_t blocks = (static_cast<size_t>(T) >> cell_shift_) + 2;
  block_cell_.assign(blocks, 0);
  int c = 0;
  for (size_t b = 0; b < blocks; ++b) {
    const std::int64_t first = static_cast<std::int64_t>(b) << cell_shift_;
    // The cell whose states hold `first` (the last cell for states past the end).
    while (c + 1 < cell_count() && state_base_[static_cast<size_t>(c) + 1] <= first) ++c;
    block_cell_[b] = c;
  }
}

std::int64_t World::table_bytes() const {
  const auto per_cell = static_cast<std::int64_t>(state_base_.size() + block_cell_.size()) * 4;
  return per_cell + safety_.bytes() + props_.index_bytes();
}

bool World::live(int c, int entry) const {
  if (!present(c)) return false;
  return (side_bit(patch(c).entries[static_cast<size_t>(entry)].side) & mask(c)) != 0 && tiles_.fed(layout_, c, entry);
}

int World::next_cell(int c, int k) const {
  const Patch& p = patch(c);
  return layout_.neighbour(c, p.exits[static_cast<size_t>(p.connections[static_cast<size_t>(k)].exit)].side);
}

int World::next_entry(int c, int k) const {
  return tiles_.exit_partner(layout_, c, patch(c).connections[static_cast<size_t>(k)].exit);
}

void World::build_tables() {
  std::vector<std::string> problems;
  const int walkable = tiles_.build(layout_, effective_, problems);
  if (!problems.empty()) {
    std::string msg = "layout needs tile kinds the library cannot serve (" + std::to_string(problems.size()) + " cells):";
    for (size_t i = 0; i < problems.size() && i < 12; ++i) msg += "\n  " + problems[i];
    if (problems.size() > 12) msg += "\n  ...";
    msg += "\nPaint those cells so their open sides match kinds the tile has (motionpatch build-tile lists them), "
           "or build the tile from takes that make the missing turns.";
    fail(msg);
  }
  require(walkable > 0, "layout: no walkable cell");
  // Props block tile connections: those cells get their own tables.
  blocked_count_ = tiles_.block(layout_, props_.blocked(*this));
}

void World::rebuild() {
  const int n = cell_count();
  pending_empty_ = 0;
  for (int c = 0; c < n; ++c)
    if (effective(c) != requested(c)) ++pending_empty_;
  build_tables();
  state_base_.assign(static_cast<size_t>(n) + 1, 0);
  for (int c = 0; c < n; ++c)
    state_base_[static_cast<size_t>(c) + 1] =
        state_base_[static_cast<size_t>(c)] + (present(c) ? static_cast<std::int32_t>(patch(c).entries.size()) : 0);
  index_state_cells();
  state_total_ = props_.build_graph(*this, tile_state_count());
  safety_.compute(*this);
  require(safety_.safe_floor_count() > 0,
          "layout: no walkable region where characters can keep walking (every route leaves the walkable cells)");
  if (goal_ >= 0) safety_.compute_goal(*this, goal_);
}

int World::inner_next_part(int slot_index, int part, int exit) const {
  const PropSlot& sl = slot(slot_index);
  const int parts = static_cast<int>(sl.links.parts.size());
  if (parts <= 1) return -1;
  const Portal& x = lib_->patches[static_cast<size_t>(sl.links.parts[static_cast<size_t>(part)].patch)]
                        .exits[static_cast<size_t>(exit)];
  // Rows join parts through faces 1 (towards the upper end) and 3 (towards the lower end).
  const int next = x.face == 1 ? part + 1 : x.face == 3 ? part - 1 : -1;
  if (next < 0 || next >= parts) return -1;
  const Patch& np = lib_->patches[static_cast<size_t>(sl.links.parts[static_cast<size_t>(next)].patch)];
  return x.partner >= 0 && static_cast<size_t>(x.partner) < np.entries.size() ? next : -1;
}

int World::prop_entry_state(int slot_index, int part, int entry) const {
  return slot(slot_index).entry_base[static_cast<size_t>(part)] + entry;
}

int World::prop_exit_state(int slot_index, int part, int exit) const {
  return slot(slot_index).exit_base[static_cast<size_t>(part)] + exit;
}

int World::destination(const Move& m) const {
  switch (m.kind) {
    case SegKind::Tile: {
      const int c2 = next_cell(m.cell, m.conn);
      const int e2 = present(c2) ? next_entry(m.cell, m.conn) : -1;
      return e2 >= 0 ? state(c2, e2) : -1;
    }
    case SegKind::BridgeIn: {
      const PropSlot& sl = slot(m.slot);
      if (sl.dead) return -1;
      return prop_entry_state(m.slot, m.part, sl.links.bridges[static_cast<size_t>(m.conn)].portal);
    }
    case SegKind::Patch: {
      if (slot(m.slot).dead) return -1;
      const Connection& cn = lib_->patches[static_cast<size_t>(m.patch)].connections[static_cast<size_t>(m.conn)];
      const int np = inner_next_part(m.slot, m.part, cn.exit);
      if (np < 0) return prop_exit_state(m.slot, m.part, cn.exit);
      const Portal& x = lib_->patches[static_cast<size_t>(m.patch)].exits[static_cast<size_t>(cn.exit)];
      return prop_entry_state(m.slot, np, x.partner);
    }
    case SegKind::BridgeOut: {
      const Bridge& b = slot(m.slot).links.bridges[static_cast<size_t>(m.conn)];
      if (!present(b.cell) || !has_table(b.cell) || static_cast<size_t>(b.tile_conn) >= patch(b.cell).connections.size())
        return -1;
      const int c2 = next_cell(b.cell, b.tile_conn);
      const int e2 = present(c2) ? next_entry(b.cell, b.tile_conn) : -1;
      return e2 >= 0 ? state(c2, e2) : -1;
    }
  }
  return -1;
}

void World::set_goal(int cell) {
  if (cell < 0) {
    goal_ = -1;
    safety_.compute_goal(*this, -1);
    return;
  }
  const std::string where = "goal cell " + cell_name(layout_, cell);
  require(cell < cell_count(), "goal cell index " + std::to_string(cell) + " is outside the layout");
  require(requested(cell) == CellType::Walkable,
          where + " is " + cell_type_name(requested(cell)) + ", not walkable: goal unreachable");
  bool any = false;
  const Patch& p = patch(cell);
  for (int e = 0; e < static_cast<int>(p.entries.size()) && !any; ++e) any = safe(state(cell, e));
  require(any, where + " is unreachable: no route on walkable cells enters it and keeps walking");
  const int old = goal_;
  goal_ = cell;
  try {
    safety_.compute_goal(*this, goal_);
  } catch (...) {
    goal_ = old;
    throw;
  }
}

void World::set_cells(const std::vector<Cell>& cells, const std::vector<std::uint8_t>& occupied) {
  require(cells.size() == layout_.cells.size() && occupied.size() == layout_.cells.size(),
          "repaint: cell list has the wrong size");
  World next = *this;
  for (size_t c = 0; c < cells.size(); ++c) {
    const CellType type = cells[c].type;
    // A cell emptied under a character keeps its old tile until vacated.
    const bool keep = type == CellType::Empty && occupied[c] && effective_[c] != CellType::Empty;
    next.layout_.cells[c] = cells[c];
    if (keep) next.layout_.cells[c].patch = layout_.cells[c].patch;
    next.effective_[c] = keep ? CellType::Forbidden : type;
    if (type != CellType::Empty) {
      const int p = next.layout_.cells[c].patch;
      require(p >= 0 && p < static_cast<int>(lib_->patches.size()) &&
                  is_floor_patch(lib_->patches[static_cast<size_t>(p)].kind),
              "repaint: cell " + cell_name(layout_, static_cast<int>(c)) + " has no tile");
    }
  }
  check_state_count(*lib_, next.layout_);  // before rebuild allocates the state tables
  next.rebuild();
  if (goal_ >= 0) {
    next.goal_ = -1;
    next.set_goal(goal_);
  }
  *this = std::move(next);
}

}  // namespace mp
