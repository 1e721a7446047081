#include "runtime/world.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <vector>
#include <string>

#include "common/error.h"
#include "library/tile_words.h"

namespace mp {

namespace {

std::string cell_name(const Layout& l, int c) {
  return "(" + std::to_string(c % l.width) + ", " + std::to_string(c / l.width) + ")";
}

// "cell (3, 2) [column 3, row 2 from the south-west]": i along +X, j along +Y.
std::string cell_words(const Layout& l, int c) {
  return "cell " + cell_name(l, c) + " [column " + std::to_string(c % l.width) + ", row " + std::to_string(c / l.width) +
         " from the south-west]";
}

inline int side_bit(Side s) { return s == Side::Face ? 0 : 1 << static_cast<int>(s); }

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

World::World(const Library& lib, Layout layout, const PropConnector& connect) : lib_(&lib), layout_(std::move(layout)) {
  init_common();
  for (int i = 0; i < prop_count(); ++i) {
    const PropInstance& inst = layout_.props[static_cast<size_t>(i)];
    if (!connect)
      fail("world: layout prop '" + inst.name + "' needs a prop connector to join it to the floor (the runtime "
           "does not search joining motions: pass props::connect_prop, as the bindings do, or the links)");
    add_slot(i, inst, connect(lib, layout_, inst));
  }
  rebuild();
}

World::World(const Library& lib, Layout layout, std::vector<PropLinks> links) : lib_(&lib), layout_(std::move(layout)) {
  init_common();
  require(links.size() == layout_.props.size(), "world: " + std::to_string(links.size()) + " prop links for " +
                                                    std::to_string(layout_.props.size()) + " layout props");
  for (int i = 0; i < prop_count(); ++i)
    add_slot(i, layout_.props[static_cast<size_t>(i)], std::move(links[static_cast<size_t>(i)]));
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
  active_.assign(layout_.props.size(), -1);
}

int World::cell_at(double x, double y) const {
  const double fi = std::floor((x - layout_.origin_x) / cell_size_), fj = std::floor((y - layout_.origin_y) / cell_size_);
  if (!(fi >= 0 && fj >= 0 && fi < layout_.width && fj < layout_.height)) return -1;
  return layout_.index(static_cast<int>(fi), static_cast<int>(fj));
}

void World::check_links(const PropInstance& inst, const PropLinks& links) const {
  const std::string where = "prop '" + inst.name + "'";
  const int parts = prop_part_count(*lib_, inst);
  require(static_cast<int>(links.parts.size()) == parts, where + ": links have " + std::to_string(links.parts.size()) +
                                                             " parts, the prop has " + std::to_string(parts));
  const int frames = lib_->motion.frame_count();
  for (int p = 0; p < parts; ++p) {
    const PlacedPart& pp = links.parts[static_cast<size_t>(p)];
    require(pp.patch == prop_part_patch(*lib_, inst, p),
            where + ": part " + std::to_string(p) + " plays patch " + std::to_string(pp.patch) + ", expected " +
                std::to_string(prop_part_patch(*lib_, inst, p)));
    require(std::isfinite(pp.x) && std::isfinite(pp.y) && std::isfinite(pp.yaw),
            where + ": part " + std::to_string(p) + " has a non-finite pose");
    const Patch& patch = lib_->patches[static_cast<size_t>(pp.patch)];
    for (const Connection& cn : patch.connections)
      require(cn.first_sample >= 0 && cn.sample_count >= 0 &&
                  static_cast<size_t>(cn.first_sample) + static_cast<size_t>(cn.sample_count) <= patch.samples.size(),
              "library patch '" + patch.name + "': a connection's samples lie outside the patch's sample list");
    for (const RootSample& rs : patch.samples)
      require(rs.frame >= 0 && rs.frame < frames, "library patch '" + patch.name + "': a root sample plays frame " +
                                                      std::to_string(rs.frame) + " of " + std::to_string(frames));
  }
  auto tile_of = [&](int cell, const std::string& what) -> const Patch& {
    require(cell >= 0 && cell < cell_count(), what + ": cell index " + std::to_string(cell) + " is outside the layout");
    const int t = layout_.cells[static_cast<size_t>(cell)].patch;
    require(t >= 0 && t < static_cast<int>(lib_->patches.size()), what + ": cell " + cell_name(layout_, cell) + " has no tile");
    return lib_->patches[static_cast<size_t>(t)];
  };
  for (size_t b = 0; b < links.bridges.size(); ++b) {
    const Bridge& br = links.bridges[b];
    const std::string bw = where + ": bridge " + std::to_string(b);
    require(br.part >= 0 && br.part < parts, bw + ": part " + std::to_string(br.part) + " out of range");
    const Patch& pp = lib_->patches[static_cast<size_t>(links.parts[static_cast<size_t>(br.part)].patch)];
    const auto portals = br.into_patch ? pp.entries.size() : pp.exits.size();
    require(br.portal >= 0 && static_cast<size_t>(br.portal) < portals,
            bw + ": patch " + (br.into_patch ? "entry " : "exit ") + std::to_string(br.portal) + " out of range");
    const Patch& tile = tile_of(br.cell, bw);
    require(br.tile_conn >= 0 && static_cast<size_t>(br.tile_conn) < tile.connections.size(),
            bw + ": tile connection " + std::to_string(br.tile_conn) + " out of range");
    if (br.into_patch)
      require(br.tile_entry >= 0 && static_cast<size_t>(br.tile_entry) < tile.entries.size(),
              bw + ": tile entry " + std::to_string(br.tile_entry) + " out of range");
    require(!br.samples.empty(), bw + ": no samples");
    for (const RootSample& rs : br.samples)
      require(rs.frame >= 0 && rs.frame < frames && std::isfinite(rs.x) && std::isfinite(rs.y) && std::isfinite(rs.yaw),
              bw + ": a sample plays frame " + std::to_string(rs.frame) + " of " + std::to_string(frames) +
                  " or is not finite");
  }
  require(links.blocked_cell.size() == links.blocked_conn.size(), where + ": blocked cell and connection lists differ in length");
  for (size_t b = 0; b < links.blocked_cell.size(); ++b) {
    const Patch& tile = tile_of(links.blocked_cell[b], where + ": blocked connection");
    require(links.blocked_conn[b] >= 0 && static_cast<size_t>(links.blocked_conn[b]) < tile.connections.size(),
            where + ": blocked connection " + std::to_string(links.blocked_conn[b]) + " out of range");
  }
}

void World::add_slot(int instance, const PropInstance& inst, PropLinks links) {
  check_links(inst, links);
  PropSlot s;
  s.instance = instance;
  s.inst = inst;
  s.links = std::move(links);
  for (const PlacedPart& pp : s.links.parts) {
    const Patch& p = lib_->patches[static_cast<size_t>(pp.patch)];
    const double cx = 0.5 * p.size_x, cy = 0.5 * p.size_y;
    // The cell under the part's centre (the nearest one if it overhangs the
    // grid): the neighbourhood avoidance and encounters look at.
    const double wx = pp.x + std::cos(pp.yaw) * cx - std::sin(pp.yaw) * cy;
    const double wy = pp.y + std::sin(pp.yaw) * cx + std::cos(pp.yaw) * cy;
    const double fi = std::floor((wx - layout_.origin_x) / cell_size_), fj = std::floor((wy - layout_.origin_y) / cell_size_);
    const int i = static_cast<int>(std::max(0.0, std::min(fi, layout_.width - 1.0)));
    const int j = static_cast<int>(std::max(0.0, std::min(fj, layout_.height - 1.0)));
    s.part_cell.push_back(layout_.index(i, j));
  }
  slots_.push_back(std::move(s));
  active_[static_cast<size_t>(instance)] = static_cast<int>(slots_.size()) - 1;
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
  PropSlot& old = next.slots_[static_cast<size_t>(active_[static_cast<size_t>(instance)])];
  if (keep_old) old.retired = true;
  else old.dead = true;
  next.add_slot(instance, inst, std::move(links));
  check_state_count(*lib_, next.layout_);  // before rebuild allocates the state tables
  next.rebuild();
  if (goal_ >= 0) {
    next.goal_ = -1;
    next.set_goal(goal_);
  }
  *this = std::move(next);
}

void World::drop_slot(int s) {
  require(s >= 0 && s < slot_count() && slots_[static_cast<size_t>(s)].retired, "drop_slot: not a retired prop slot");
  World next = *this;
  next.slots_[static_cast<size_t>(s)].dead = true;  // links stay: this step's synthesis may still read them
  next.rebuild();
  *this = std::move(next);
}

std::shared_ptr<const TileTable> World::table_for(int patch_index, int m) {
  auto key = std::make_pair(patch_index, m);
  auto it = cache_.find(key);
  if (it != cache_.end()) return it->second;
  auto t = make_table(patch_index, m, nullptr);
  cache_[key] = t;
  return t;
}

std::shared_ptr<const TileTable> World::make_table(int patch_index, int m, const std::vector<std::int32_t>* blocked) const {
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
    if (blocked && std::binary_search(blocked->begin(), blocked->end(), k)) continue;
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
  t->out_side.resize(usable.size());
  t->out_partner.resize(usable.size());
  for (int k : usable) {
    const Connection& cn = p.connections[static_cast<size_t>(k)];
    const Portal& x = p.exits[static_cast<size_t>(cn.exit)];
    ++t->side_count[static_cast<size_t>(cn.entry) * 4 + static_cast<size_t>(x.side)];
    const size_t q = static_cast<size_t>(fo[static_cast<size_t>(cn.entry)]++);
    t->out_conn[q] = k;
    t->out_side[q] = static_cast<std::uint8_t>(x.side);
    t->out_partner[q] = x.partner;
    t->in_conn[static_cast<size_t>(fi[static_cast<size_t>(cn.exit)]++)] = k;
  }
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
    const std::string where = cell_words(layout_, c) + ", tile '" + p.name + "', open to " + sides_words(m) + " (" +
                              kind_words(m) + ")";
    if (m == 0) {
      problems.push_back(where + ": no present neighbour with the same tile, a character could never leave it");
      continue;
    }
    if (!((p.complete_masks >> m) & 1)) {
      const std::string why = missing_ways(p, m);
      problems.push_back(where + ": the tile has no motion for this kind of cell" +
                         (why.empty() ? std::string(" (the library marks the kind incomplete)") : ": " + why));
      continue;
    }
    auto t = table_for(layout_.cells[static_cast<size_t>(c)].patch, m);
    // Trust, but check: every entry on an open side must have a way out.
    for (int e = 0; e < static_cast<int>(p.entries.size()); ++e) {
      if (!(side_bit(p.entries[static_cast<size_t>(e)].side) & m)) continue;
      if (t->out_begin[static_cast<size_t>(e) + 1] == t->out_begin[static_cast<size_t>(e)]) {
        problems.push_back(where + ": entry " + std::to_string(e) + " (from the " +
                           side_word(p.entries[static_cast<size_t>(e)].side) + ") has no connection out through " +
                           sides_words(m));
        break;
      }
    }
    tables_[static_cast<size_t>(c)] = t;
  }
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
  {
    std::map<int, std::vector<std::int32_t>> blocked;
    for (const PropSlot& sl : slots_) {
      if (sl.retired || sl.dead) continue;
      for (size_t b = 0; b < sl.links.blocked_cell.size(); ++b) {
        const int c = sl.links.blocked_cell[b];
        if (c < 0 || c >= n || !tables_[static_cast<size_t>(c)]) continue;
        if (sl.links.blocked_conn[b] < 0 || static_cast<size_t>(sl.links.blocked_conn[b]) >= patch(c).connections.size()) continue;
        blocked[c].push_back(sl.links.blocked_conn[b]);
      }
    }
    blocked_count_ = 0;
    for (auto& [c, list] : blocked) {
      std::sort(list.begin(), list.end());
      list.erase(std::unique(list.begin(), list.end()), list.end());
      blocked_count_ += static_cast<int>(list.size());
      tables_[static_cast<size_t>(c)] = make_table(layout_.cells[static_cast<size_t>(c)].patch, masks_[static_cast<size_t>(c)], &list);
    }
  }
  state_base_.assign(static_cast<size_t>(n) + 1, 0);
  for (int c = 0; c < n; ++c)
    state_base_[static_cast<size_t>(c) + 1] =
        state_base_[static_cast<size_t>(c)] + (present(c) ? static_cast<std::int32_t>(patch(c).entries.size()) : 0);
  build_prop_graph();
  compute_safe();
  require(safe_floor_count_ > 0,
          "layout: no walkable region where characters can keep walking (every route leaves the walkable cells)");
  compute_dist_safe();
  compute_prop_distances();
  if (goal_ >= 0) compute_dist_goal();
}

void World::compute_prop_distances() {
  // Per prop: BFS backwards over safe tile states from the states where a
  // usable bridge into it starts (into a safe prop entry), kPropReach deep.
  const int T = tile_state_count();
  prop_dist_.assign(static_cast<size_t>(prop_count()), {});
  std::vector<std::int32_t> frontier, next;
  for (int i = 0; i < prop_count(); ++i) {
    auto& d = prop_dist_[static_cast<size_t>(i)];
    d.assign(static_cast<size_t>(T), kPropFar);
    frontier.clear();
    const int si = active_[static_cast<size_t>(i)];
    for (int s = 0; s < T; ++s) {
      if (!safe_[static_cast<size_t>(s)]) continue;
      for (std::int32_t q = xout_begin_[static_cast<size_t>(s)]; q < xout_begin_[static_cast<size_t>(s) + 1]; ++q) {
        const PropEdge& e = xout_[static_cast<size_t>(q)];
        if (e.move.kind == SegKind::BridgeIn && e.move.slot == si && safe_[static_cast<size_t>(e.to)]) {
          d[static_cast<size_t>(s)] = 0;
          frontier.push_back(s);
          break;
        }
      }
    }
    for (int depth = 1; depth <= kPropReach && !frontier.empty(); ++depth) {
      next.clear();
      for (int s : frontier) {
        const int c2 = state_cell(s);
        for_each_predecessor(c2, s - state_base_[static_cast<size_t>(c2)], [&](int c, int e) {
          const int sp = state(c, e);
          if (!safe_[static_cast<size_t>(sp)] || d[static_cast<size_t>(sp)] != kPropFar) return;
          d[static_cast<size_t>(sp)] = static_cast<std::uint8_t>(depth);
          next.push_back(sp);
        });
      }
      std::swap(frontier, next);
    }
  }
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

int World::inner_next_part(int slot, int part, int exit) const {
  const PropSlot& sl = slots_[static_cast<size_t>(slot)];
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

int World::prop_entry_state(int slot, int part, int entry) const {
  return slots_[static_cast<size_t>(slot)].entry_base[static_cast<size_t>(part)] + entry;
}

int World::prop_exit_state(int slot, int part, int exit) const {
  return slots_[static_cast<size_t>(slot)].exit_base[static_cast<size_t>(part)] + exit;
}

int World::destination(const Move& m) const {
  switch (m.kind) {
    case SegKind::Tile: {
      const int c2 = next_cell(m.cell, m.conn);
      return present(c2) ? state(c2, next_entry(m.cell, m.conn)) : -1;
    }
    case SegKind::BridgeIn: {
      const PropSlot& sl = slots_[static_cast<size_t>(m.slot)];
      if (sl.dead) return -1;
      return prop_entry_state(m.slot, m.part, sl.links.bridges[static_cast<size_t>(m.conn)].portal);
    }
    case SegKind::Patch: {
      if (slots_[static_cast<size_t>(m.slot)].dead) return -1;
      const Connection& cn = lib_->patches[static_cast<size_t>(m.patch)].connections[static_cast<size_t>(m.conn)];
      const int np = inner_next_part(m.slot, m.part, cn.exit);
      if (np < 0) return prop_exit_state(m.slot, m.part, cn.exit);
      const Portal& x = lib_->patches[static_cast<size_t>(m.patch)].exits[static_cast<size_t>(cn.exit)];
      return prop_entry_state(m.slot, np, x.partner);
    }
    case SegKind::BridgeOut: {
      const Bridge& b = slots_[static_cast<size_t>(m.slot)].links.bridges[static_cast<size_t>(m.conn)];
      if (!present(b.cell) || !has_table(b.cell) || static_cast<size_t>(b.tile_conn) >= patch(b.cell).connections.size())
        return -1;
      const int c2 = next_cell(b.cell, b.tile_conn);
      if (!present(c2) || layout_.cells[static_cast<size_t>(c2)].patch != layout_.cells[static_cast<size_t>(b.cell)].patch)
        return -1;
      return state(c2, next_entry(b.cell, b.tile_conn));
    }
  }
  return -1;
}

void World::build_prop_graph() {
  // Prop states after the tile states: per live slot and part, entries then exits.
  const int T = tile_state_count();
  int next = T;
  pslot_.clear();
  ppart_.clear();
  pportal_.clear();
  pexit_.clear();
  for (int si = 0; si < slot_count(); ++si) {
    PropSlot& sl = slots_[static_cast<size_t>(si)];
    sl.entry_base.assign(sl.links.parts.size(), -1);
    sl.exit_base.assign(sl.links.parts.size(), -1);
    if (sl.dead) continue;
    for (size_t p = 0; p < sl.links.parts.size(); ++p) {
      const Patch& patch_p = lib_->patches[static_cast<size_t>(sl.links.parts[p].patch)];
      for (int pass = 0; pass < 2; ++pass) {
        const int count = static_cast<int>(pass == 0 ? patch_p.entries.size() : patch_p.exits.size());
        (pass == 0 ? sl.entry_base : sl.exit_base)[p] = next;
        for (int i = 0; i < count; ++i) {
          pslot_.push_back(si);
          ppart_.push_back(static_cast<std::int32_t>(p));
          pportal_.push_back(i);
          pexit_.push_back(static_cast<std::uint8_t>(pass));
        }
        next += count;
      }
    }
  }
  state_total_ = next;
  // Prop edges, grouped by source state (stable: link order within a state).
  std::vector<std::pair<std::int32_t, PropEdge>> edges;
  idle_bridges_ = 0;
  for (int si = 0; si < slot_count(); ++si) {
    const PropSlot& sl = slots_[static_cast<size_t>(si)];
    if (sl.dead) continue;
    for (size_t bi = 0; bi < sl.links.bridges.size(); ++bi) {
      const Bridge& b = sl.links.bridges[bi];
      PropEdge e;
      e.move.cell = b.cell;
      e.move.conn = static_cast<std::int32_t>(bi);
      e.move.slot = si;
      e.move.part = b.part;
      if (b.into_patch) {
        if (sl.retired) continue;  // nobody enters a moved prop's old place
        e.move.kind = SegKind::BridgeIn;
        if (!present(b.cell) || !has_table(b.cell) || static_cast<size_t>(b.tile_entry) >= patch(b.cell).entries.size() ||
            !live(b.cell, b.tile_entry)) {
          ++idle_bridges_;
          continue;
        }
        e.to = prop_entry_state(si, b.part, b.portal);
        edges.push_back({state(b.cell, b.tile_entry), e});
      } else {
        e.move.kind = SegKind::BridgeOut;
        e.to = destination(e.move);
        // The bridge ends on the tile connection's exit: that side must be open.
        if (e.to >= 0) {
          const Patch& tp = patch(b.cell);
          const Side side = tp.exits[static_cast<size_t>(tp.connections[static_cast<size_t>(b.tile_conn)].exit)].side;
          if (!(side_bit(side) & mask(b.cell)) || !live(state_cell(e.to), e.to - state_base_[static_cast<size_t>(state_cell(e.to))]))
            e.to = -1;
        }
        if (e.to < 0) {
          ++idle_bridges_;
          continue;
        }
        edges.push_back({prop_exit_state(si, b.part, b.portal), e});
      }
    }
    for (size_t p = 0; p < sl.links.parts.size(); ++p) {
      const int pi = sl.links.parts[p].patch;
      const Patch& patch_p = lib_->patches[static_cast<size_t>(pi)];
      for (size_t k = 0; k < patch_p.connections.size(); ++k) {
        const Connection& cn = patch_p.connections[k];
        if (cn.entry < 0 || static_cast<size_t>(cn.entry) >= patch_p.entries.size() || cn.exit < 0 ||
            static_cast<size_t>(cn.exit) >= patch_p.exits.size() || cn.sample_count <= 0)
          continue;
        PropEdge e;
        e.move.kind = SegKind::Patch;
        e.move.cell = sl.part_cell[p];
        e.move.patch = pi;
        e.move.conn = static_cast<std::int32_t>(k);
        e.move.slot = si;
        e.move.part = static_cast<std::int32_t>(p);
        e.to = destination(e.move);
        edges.push_back({prop_entry_state(si, static_cast<int>(p), cn.entry), e});
      }
    }
  }
  std::stable_sort(edges.begin(), edges.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  xout_begin_.assign(static_cast<size_t>(state_total_) + 1, 0);
  xin_begin_.assign(static_cast<size_t>(state_total_) + 1, 0);
  xout_.clear();
  xout_.reserve(edges.size());
  for (const auto& [from, e] : edges) {
    ++xout_begin_[static_cast<size_t>(from) + 1];
    ++xin_begin_[static_cast<size_t>(e.to) + 1];
    xout_.push_back(e);
  }
  for (int s = 0; s < state_total_; ++s) {
    xout_begin_[static_cast<size_t>(s) + 1] += xout_begin_[static_cast<size_t>(s)];
    xin_begin_[static_cast<size_t>(s) + 1] += xin_begin_[static_cast<size_t>(s)];
  }
  xin_.assign(edges.size(), 0);
  std::vector<std::int32_t> fill(xin_begin_.begin(), xin_begin_.end() - 1);
  for (const auto& [from, e] : edges) xin_[static_cast<size_t>(fill[static_cast<size_t>(e.to)]++)] = from;
}

void World::compute_safe() {
  // Floor: the greatest set of walkable tile states that each keep a tile
  // successor in the set (count successors on walkable cells, then peel
  // states whose count drops to 0). Props play no part: a full seat must
  // never leave anybody without a way on.
  const int S = state_count();
  safe_.assign(static_cast<size_t>(S), 0);
  std::vector<std::int32_t> count(static_cast<size_t>(tile_state_count()), 0);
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
  safe_floor_count_ = 0;
  for (auto v : safe_) safe_floor_count_ += v;
  // Props: a prop state is safe when its moves reach the safe floor
  // (backwards from the safe floor states through prop edges).
  const int T = tile_state_count();
  for (int s = 0; s < T; ++s)
    if (safe_[static_cast<size_t>(s)] && xin_begin_[static_cast<size_t>(s) + 1] > xin_begin_[static_cast<size_t>(s)])
      work.push_back(s);
  while (!work.empty()) {
    const int s = work.back();
    work.pop_back();
    for (std::int32_t q = xin_begin_[static_cast<size_t>(s)]; q < xin_begin_[static_cast<size_t>(s) + 1]; ++q) {
      const int src = xin_[static_cast<size_t>(q)];
      if (src < T || safe_[static_cast<size_t>(src)]) continue;
      safe_[static_cast<size_t>(src)] = 1;
      work.push_back(src);
    }
  }
  safe_count_ = 0;
  for (auto v : safe_) safe_count_ += v;
}

void World::compute_dist_safe() {
  // How many moves a character needs to get back onto safe ground: 0 on
  // safe states; for the (usually few) others, relax d(s) = 1 + min over
  // successors until nothing changes (each pass settles at least one more
  // ring, so passes <= the largest distance). Bridges in are not counted:
  // a prop may be full.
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
  for (int s = tile_state_count(); s < S; ++s) {
    if (safe_[static_cast<size_t>(s)]) dist_safe_[static_cast<size_t>(s)] = 0;
    else unsafe.push_back(s);
  }
  for (bool changed = !unsafe.empty(); changed;) {
    changed = false;
    for (int s : unsafe) {
      std::int32_t best = dist_safe_[static_cast<size_t>(s)];
      for_each_move(s, [&](const Move& m, int to) {
        if (to < 0 || m.kind == SegKind::BridgeIn) return;
        const std::int32_t d2 = dist_safe_[static_cast<size_t>(to)];
        if (d2 != kFar && d2 + 1 < best) best = d2 + 1;
      });
      if (best < dist_safe_[static_cast<size_t>(s)]) {
        dist_safe_[static_cast<size_t>(s)] = best;
        changed = true;
      }
    }
  }
}

void World::compute_dist_goal() {
  // The flow field of the goal behaviour, shared by every character: BFS
  // backwards from the goal cell's safe states through safe states only
  // (tile connections and prop moves: a row of obstacles can be a route).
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
  const int T = tile_state_count();
  while (!queue.empty()) {
    const int s = queue.front();
    queue.pop_front();
    const std::int32_t d = dist_goal_[static_cast<size_t>(s)] + 1;
    auto visit = [&](int sp) {
      if (!safe_[static_cast<size_t>(sp)] || dist_goal_[static_cast<size_t>(sp)] != kFar) return;
      dist_goal_[static_cast<size_t>(sp)] = d;
      queue.push_back(sp);
    };
    if (s < T) {
      const int c2 = state_cell(s);
      for_each_predecessor(c2, s - state_base_[static_cast<size_t>(c2)], [&](int c, int e) { visit(state(c, e)); });
    }
    for (std::int32_t q = xin_begin_[static_cast<size_t>(s)]; q < xin_begin_[static_cast<size_t>(s) + 1]; ++q)
      visit(xin_[static_cast<size_t>(q)]);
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
  check_state_count(*lib_, next.layout_);  // before rebuild allocates the state tables
  next.rebuild();
  if (goal_ >= 0) {
    next.goal_ = -1;
    next.set_goal(goal_);
  }
  *this = std::move(next);
}

}  // namespace mp
