#include "runtime/world.h"

#include <algorithm>
#include <deque>
#include <vector>
#include <string>

#include "common/error.h"

namespace mp {

namespace {

std::string cell_name(const Layout& l, int c) {
  return "(" + std::to_string(c % l.width) + ", " + std::to_string(c / l.width) + ")";
}

std::string mask_name(int m) {
  static const char* names[4] = {"S", "E", "N", "W"};
  std::string s;
  for (int b = 0; b < 4; ++b)
    if (m & (1 << b)) s += names[b];
  return s.empty() ? "none" : s;
}

inline int side_bit(Side s) { return s == Side::Face ? 0 : 1 << static_cast<int>(s); }

}  // namespace

World::World(const Library& lib, Layout layout) : lib_(&lib), layout_(std::move(layout)) {
  layout_.validate(lib);
  for (const Cell& cell : layout_.cells)
    if (cell.type != CellType::Empty) {
      cell_size_ = lib.patches[static_cast<size_t>(cell.patch)].size_x;
      break;
    }
  layout_.cell_size = cell_size_;
  // Portal partners per patch (entry -> the exits that lead into it).
  partner_begin_.resize(lib.patches.size());
  partner_exits_.resize(lib.patches.size());
  for (size_t p = 0; p < lib.patches.size(); ++p) {
    const Patch& patch = lib.patches[p];
    const int entries = static_cast<int>(patch.entries.size());
    std::vector<std::int32_t> count(static_cast<size_t>(entries) + 1, 0);
    for (const Portal& x : patch.exits)
      if (x.partner >= 0 && x.partner < entries) ++count[static_cast<size_t>(x.partner) + 1];
    for (int e = 0; e < entries; ++e) count[static_cast<size_t>(e) + 1] += count[static_cast<size_t>(e)];
    std::vector<std::int32_t> fill(count.begin(), count.end() - 1), out(static_cast<size_t>(count.back()));
    for (int x = 0; x < static_cast<int>(patch.exits.size()); ++x) {
      const int e = patch.exits[static_cast<size_t>(x)].partner;
      if (e >= 0 && e < entries) out[static_cast<size_t>(fill[static_cast<size_t>(e)]++)] = x;
    }
    partner_begin_[p] = std::move(count);
    partner_exits_[p] = std::move(out);
  }
  effective_.resize(layout_.cells.size());
  for (size_t c = 0; c < layout_.cells.size(); ++c) effective_[c] = layout_.cells[c].type;
  rebuild();
}

std::shared_ptr<const TileTable> World::table_for(int patch_index, int m) {
  auto key = std::make_pair(patch_index, m);
  auto it = cache_.find(key);
  if (it != cache_.end()) return it->second;
  const Patch& p = lib_->patches[static_cast<size_t>(patch_index)];
  auto t = std::make_shared<TileTable>();
  t->patch = patch_index;
  t->mask = m;
  const int entries = static_cast<int>(p.entries.size()), exits = static_cast<int>(p.exits.size());
  std::vector<std::int32_t> usable;
  for (int k = 0; k < static_cast<int>(p.connections.size()); ++k) {
    const Connection& cn = p.connections[static_cast<size_t>(k)];
    if (!((cn.valid_masks >> m) & 1)) continue;
    if (cn.entry < 0 || cn.entry >= entries || cn.exit < 0 || cn.exit >= exits || cn.sample_count <= 0) continue;
    const Portal& x = p.exits[static_cast<size_t>(cn.exit)];
    if (x.partner < 0 || x.partner >= entries) continue;
    if (!(side_bit(x.side) & m) || !(side_bit(p.entries[static_cast<size_t>(cn.entry)].side) & m)) continue;
    usable.push_back(k);
  }
  t->out_begin.assign(static_cast<size_t>(entries) + 1, 0);
  t->in_begin.assign(static_cast<size_t>(exits) + 1, 0);
  for (int k : usable) {
    ++t->out_begin[static_cast<size_t>(p.connections[static_cast<size_t>(k)].entry) + 1];
    ++t->in_begin[static_cast<size_t>(p.connections[static_cast<size_t>(k)].exit) + 1];
  }
  for (int e = 0; e < entries; ++e) t->out_begin[static_cast<size_t>(e) + 1] += t->out_begin[static_cast<size_t>(e)];
  for (int x = 0; x < exits; ++x) t->in_begin[static_cast<size_t>(x) + 1] += t->in_begin[static_cast<size_t>(x)];
  t->out_conn.resize(usable.size());
  t->in_conn.resize(usable.size());
  std::vector<std::int32_t> fo(t->out_begin.begin(), t->out_begin.end() - 1), fi(t->in_begin.begin(), t->in_begin.end() - 1);
  t->side_count.assign(static_cast<size_t>(entries) * 4, 0);
  for (int k : usable) {
    const Connection& cn = p.connections[static_cast<size_t>(k)];
    ++t->side_count[static_cast<size_t>(cn.entry) * 4 + static_cast<size_t>(p.exits[static_cast<size_t>(cn.exit)].side)];
    t->out_conn[static_cast<size_t>(fo[static_cast<size_t>(cn.entry)]++)] = k;
    t->in_conn[static_cast<size_t>(fi[static_cast<size_t>(cn.exit)]++)] = k;
  }
  cache_[key] = t;
  return t;
}

int World::state_cell(int s) const {
  auto it = std::upper_bound(state_base_.begin(), state_base_.end(), s);
  return static_cast<int>(it - state_base_.begin()) - 1;
}

bool World::live(int c, int entry) const {
  if (!present(c)) return false;
  return (side_bit(patch(c).entries[static_cast<size_t>(entry)].side) & mask(c)) != 0;
}

int World::next_cell(int c, int k) const {
  const Patch& p = patch(c);
  return layout_.neighbour(c, p.exits[static_cast<size_t>(p.connections[static_cast<size_t>(k)].exit)].side);
}

int World::next_entry(int c, int k) const {
  const Patch& p = patch(c);
  return p.exits[static_cast<size_t>(p.connections[static_cast<size_t>(k)].exit)].partner;
}

void World::rebuild() {
  const int n = cell_count();
  masks_.assign(static_cast<size_t>(n), 0);
  nb_.resize(static_cast<size_t>(n) * 4);
  for (int c = 0; c < n; ++c)
    for (int sd = 0; sd < 4; ++sd) nb_[static_cast<size_t>(c) * 4 + static_cast<size_t>(sd)] = layout_.neighbour(c, static_cast<Side>(sd));
  tables_.assign(static_cast<size_t>(n), nullptr);
  std::vector<std::string> problems;
  int walkable = 0;
  pending_empty_ = 0;
  for (int c = 0; c < n; ++c) {
    if (effective(c) != requested(c)) ++pending_empty_;
    if (!present(c)) continue;
    if (effective(c) == CellType::Walkable) ++walkable;
    int m = 0;
    for (int s = 0; s < 4; ++s) {
      const int nb = layout_.neighbour(c, static_cast<Side>(s));
      if (present(nb) && layout_.cells[static_cast<size_t>(nb)].patch == layout_.cells[static_cast<size_t>(c)].patch)
        m |= 1 << s;
    }
    masks_[static_cast<size_t>(c)] = static_cast<std::uint8_t>(m);
    const Patch& p = patch(c);
    const std::string where = "cell " + cell_name(layout_, c) + " (tile '" + p.name + "', open sides " + mask_name(m) + ")";
    if (m == 0) {
      problems.push_back(where + ": no present neighbour with the same tile, a character could never leave it");
      continue;
    }
    if (!((p.complete_masks >> m) & 1)) {
      problems.push_back(where + ": the tile is not complete for this kind (Patch::complete_masks lacks bit " +
                         std::to_string(m) + ")");
      continue;
    }
    auto t = table_for(layout_.cells[static_cast<size_t>(c)].patch, m);
    // Trust, but check: every entry on an open side must have a way out.
    for (int e = 0; e < static_cast<int>(p.entries.size()); ++e) {
      if (!(side_bit(p.entries[static_cast<size_t>(e)].side) & m)) continue;
      if (t->out_begin[static_cast<size_t>(e) + 1] == t->out_begin[static_cast<size_t>(e)]) {
        problems.push_back(where + ": entry " + std::to_string(e) + " has no connection out through an open side");
        break;
      }
    }
    tables_[static_cast<size_t>(c)] = t;
  }
  if (!problems.empty()) {
    std::string msg = "layout needs tile kinds the library cannot serve (" + std::to_string(problems.size()) + " cells):";
    for (size_t i = 0; i < problems.size() && i < 12; ++i) msg += "\n  " + problems[i];
    if (problems.size() > 12) msg += "\n  ...";
    fail(msg);
  }
  require(walkable > 0, "layout: no walkable cell");
  state_base_.assign(static_cast<size_t>(n) + 1, 0);
  for (int c = 0; c < n; ++c)
    state_base_[static_cast<size_t>(c) + 1] =
        state_base_[static_cast<size_t>(c)] + (present(c) ? static_cast<std::int32_t>(patch(c).entries.size()) : 0);
  compute_safe();
  require(safe_count_ > 0,
          "layout: no walkable region where characters can keep walking (every route leaves the walkable cells)");
  compute_dist_safe();
  if (goal_ >= 0) compute_dist_goal();
}

template <class F>
void World::for_each_predecessor(int c2, int e2, F&& f) const {
  // The cell c on the entry's side delivers into (c2, e2) through the exits
  // whose partner is e2; every connection of c ending at such an exit leads here.
  const Patch& p2 = patch(c2);
  const int c = layout_.neighbour(c2, p2.entries[static_cast<size_t>(e2)].side);
  if (!present(c) || !tables_[static_cast<size_t>(c)] ||
      layout_.cells[static_cast<size_t>(c)].patch != layout_.cells[static_cast<size_t>(c2)].patch)
    return;
  const TileTable& t = *tables_[static_cast<size_t>(c)];
  const size_t p = static_cast<size_t>(layout_.cells[static_cast<size_t>(c)].patch);
  const Patch& patch_c = lib_->patches[p];
  const auto& pb = partner_begin_[p];
  const auto& px = partner_exits_[p];
  for (std::int32_t i = pb[static_cast<size_t>(e2)]; i < pb[static_cast<size_t>(e2) + 1]; ++i) {
    const int x = px[static_cast<size_t>(i)];
    if (patch_c.exits[static_cast<size_t>(x)].side != opposite(p2.entries[static_cast<size_t>(e2)].side)) continue;
    for (std::int32_t q = t.in_begin[static_cast<size_t>(x)]; q < t.in_begin[static_cast<size_t>(x) + 1]; ++q)
      f(c, patch_c.connections[static_cast<size_t>(t.in_conn[static_cast<size_t>(q)])].entry);
  }
}

void World::compute_safe() {
  // Greatest set of walkable states that each keep a successor in the set:
  // count successors on walkable cells, then peel states whose count drops to 0.
  const int S = state_count();
  safe_.assign(static_cast<size_t>(S), 0);
  std::vector<std::int32_t> count(static_cast<size_t>(S), 0);
  std::vector<std::int32_t> work;
  for (int c = 0; c < cell_count(); ++c) {
    if (effective(c) != CellType::Walkable) continue;
    const TileTable& t = table(c);
    const Patch& p = patch(c);
    int walk_side[4];
    for (int sd = 0; sd < 4; ++sd) {
      const int nc = nb_[static_cast<size_t>(c) * 4 + static_cast<size_t>(sd)];
      walk_side[sd] = nc >= 0 && effective(nc) == CellType::Walkable &&
                      layout_.cells[static_cast<size_t>(nc)].patch == layout_.cells[static_cast<size_t>(c)].patch;
    }
    for (int e = 0; e < static_cast<int>(p.entries.size()); ++e) {
      if (!live(c, e)) continue;
      int n = 0;
      for (int sd = 0; sd < 4; ++sd)
        if (walk_side[sd]) n += t.side_count[static_cast<size_t>(e) * 4 + static_cast<size_t>(sd)];
      const int s = state(c, e);
      count[static_cast<size_t>(s)] = n;
      safe_[static_cast<size_t>(s)] = 1;
      if (n == 0) work.push_back(s);
    }
  }
  for (int s : work) safe_[static_cast<size_t>(s)] = 0;
  while (!work.empty()) {
    const int s = work.back();
    work.pop_back();
    const int c2 = state_cell(s);
    for_each_predecessor(c2, s - state_base_[static_cast<size_t>(c2)], [&](int c, int e) {
      const int sp = state(c, e);
      if (!safe_[static_cast<size_t>(sp)]) return;
      if (--count[static_cast<size_t>(sp)] == 0) {
        safe_[static_cast<size_t>(sp)] = 0;
        work.push_back(sp);
      }
    });
  }
  safe_count_ = 0;
  for (auto v : safe_) safe_count_ += v;
}

void World::compute_dist_safe() {
  // How many connections a character needs to get back onto safe ground:
  // 0 on safe states; for the (usually few) others, relax
  // d(s) = 1 + min over successors until nothing changes (each pass settles
  // at least one more ring, so passes <= the largest distance).
  const int S = state_count();
  dist_safe_.assign(static_cast<size_t>(S), kFar);
  std::vector<std::int32_t> unsafe;
  for (int c = 0; c < cell_count(); ++c) {
    if (!present(c)) continue;
    for (int e = 0; e < static_cast<int>(patch(c).entries.size()); ++e) {
      const int s = state(c, e);
      if (safe_[static_cast<size_t>(s)]) dist_safe_[static_cast<size_t>(s)] = 0;
      else if (live(c, e)) unsafe.push_back(s);
    }
  }
  for (bool changed = !unsafe.empty(); changed;) {
    changed = false;
    for (int s : unsafe) {
      const int c = state_cell(s), e = s - state_base_[static_cast<size_t>(c)];
      const TileTable& t = table(c);
      std::int32_t best = dist_safe_[static_cast<size_t>(s)];
      for (std::int32_t q = t.out_begin[static_cast<size_t>(e)]; q < t.out_begin[static_cast<size_t>(e) + 1]; ++q) {
        const int k = t.out_conn[static_cast<size_t>(q)];
        const int c2 = next_cell(c, k);
        if (!present(c2)) continue;
        const std::int32_t d2 = dist_safe_[static_cast<size_t>(state(c2, next_entry(c, k)))];
        if (d2 != kFar && d2 + 1 < best) best = d2 + 1;
      }
      if (best < dist_safe_[static_cast<size_t>(s)]) {
        dist_safe_[static_cast<size_t>(s)] = best;
        changed = true;
      }
    }
  }
}

void World::compute_dist_goal() {
  // The flow field of the goal behaviour, shared by every character: BFS
  // backwards from the goal cell's safe states through safe states only.
  const int S = state_count();
  dist_goal_.assign(static_cast<size_t>(S), kFar);
  std::deque<std::int32_t> queue;
  const Patch& p = patch(goal_);
  for (int e = 0; e < static_cast<int>(p.entries.size()); ++e) {
    const int s = state(goal_, e);
    if (safe_[static_cast<size_t>(s)]) {
      dist_goal_[static_cast<size_t>(s)] = 0;
      queue.push_back(s);
    }
  }
  while (!queue.empty()) {
    const int s = queue.front();
    queue.pop_front();
    const int c2 = state_cell(s);
    const std::int32_t d = dist_goal_[static_cast<size_t>(s)] + 1;
    for_each_predecessor(c2, s - state_base_[static_cast<size_t>(c2)], [&](int c, int e) {
      const int sp = state(c, e);
      if (!safe_[static_cast<size_t>(sp)] || dist_goal_[static_cast<size_t>(sp)] != kFar) return;
      dist_goal_[static_cast<size_t>(sp)] = d;
      queue.push_back(sp);
    });
  }
}

void World::set_goal(int cell) {
  if (cell < 0) {
    goal_ = -1;
    dist_goal_.clear();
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
    compute_dist_goal();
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
                  lib_->patches[static_cast<size_t>(p)].kind == PatchKind::Tile,
              "repaint: cell " + cell_name(layout_, static_cast<int>(c)) + " has no tile");
    }
  }
  next.rebuild();
  if (goal_ >= 0) {
    next.goal_ = -1;
    next.set_goal(goal_);
  }
  *this = std::move(next);
}

}  // namespace mp
