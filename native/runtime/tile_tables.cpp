#include "runtime/tile_tables.h"

#include <algorithm>

#include "library/tile_words.h"

namespace mp {

namespace {

// "cell (3, 2) [column 3, row 2 from the south-west]": i along +X, j along +Y.
std::string cell_words(const Layout& l, int c) {
  return "cell (" + std::to_string(c % l.width) + ", " + std::to_string(c / l.width) + ") [column " +
         std::to_string(c % l.width) + ", row " + std::to_string(c / l.width) + " from the south-west]";
}

}  // namespace

TileTables::TileTables(const Library& lib) : lib_(&lib) {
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
}

int TileTables::build(const Layout& layout, const std::vector<CellType>& effective, std::vector<std::string>& problems) {
  const int n = layout.width * layout.height;
  masks_.assign(static_cast<size_t>(n), 0);
  nb_.resize(static_cast<size_t>(n) * 4);
  for (int c = 0; c < n; ++c)
    for (int sd = 0; sd < 4; ++sd) nb_[static_cast<size_t>(c) * 4 + static_cast<size_t>(sd)] = layout.neighbour(c, static_cast<Side>(sd));
  side_join_.assign(static_cast<size_t>(n) * 4, -1);
  feed_join_.assign(static_cast<size_t>(n) * 4, -1);
  tables_.assign(static_cast<size_t>(n), nullptr);
  int walkable = 0;
  // Masks first: serving a cell asks whether its neighbours' exits reach its entries.
  for (int c = 0; c < n; ++c)
    if (effective[static_cast<size_t>(c)] != CellType::Empty)
      masks_[static_cast<size_t>(c)] = static_cast<std::uint8_t>(open_sides(layout, effective, c));
  for (int c = 0; c < n; ++c) {
    if (effective[static_cast<size_t>(c)] == CellType::Empty) continue;
    if (effective[static_cast<size_t>(c)] == CellType::Walkable) ++walkable;
    const std::string problem = serve_cell(layout, c, masks_[static_cast<size_t>(c)]);
    if (!problem.empty()) problems.push_back(problem);
  }
  return walkable;
}

int TileTables::open_sides(const Layout& layout, const std::vector<CellType>& effective, int c) {
  const int patch = layout.cells[static_cast<size_t>(c)].patch;
  int m = 0;
  for (int s = 0; s < 4; ++s) {
    const int nb = layout.neighbour(c, static_cast<Side>(s));
    if (nb < 0 || effective[static_cast<size_t>(nb)] == CellType::Empty) continue;
    const int other = layout.cells[static_cast<size_t>(nb)].patch;
    if (other == patch) {
      m |= 1 << s;
      continue;
    }
    // Another patch: open where the portals meet, in either direction (the rule is symmetric).
    const int out = join_id(patch, static_cast<Side>(s), other);
    const int in = join_id(other, opposite(static_cast<Side>(s)), patch);
    if (joins_[static_cast<size_t>(out)]->matches == 0 && joins_[static_cast<size_t>(in)]->matches == 0) continue;
    m |= 1 << s;
    side_join_[static_cast<size_t>(c) * 4 + static_cast<size_t>(s)] = out;
    feed_join_[static_cast<size_t>(c) * 4 + static_cast<size_t>(s)] = in;
  }
  return m;
}

int TileTables::join_id(int from_patch, Side s, int to_patch) {
  const std::array<int, 3> key{from_patch, static_cast<int>(s), to_patch};
  auto it = join_ids_.find(key);
  if (it != join_ids_.end()) return it->second;
  joins_.push_back(std::make_shared<const PortalJoin>(join_portals(
      lib_->patches[static_cast<size_t>(from_patch)], s, lib_->patches[static_cast<size_t>(to_patch)])));
  const int id = static_cast<int>(joins_.size()) - 1;
  join_ids_[key] = id;
  return id;
}

int TileTables::exit_partner(const Layout& layout, int c, int x) const {
  const Patch& p = lib_->patches[static_cast<size_t>(layout.cells[static_cast<size_t>(c)].patch)];
  const Side s = p.exits[static_cast<size_t>(x)].side;
  if (s == Side::Face) return -1;
  if (const PortalJoin* j = out_join(c, s)) return j->entry_of_exit[static_cast<size_t>(x)];
  const int nb = nb_[static_cast<size_t>(c) * 4 + static_cast<size_t>(s)];
  if (nb >= 0 && layout.cells[static_cast<size_t>(nb)].patch != layout.cells[static_cast<size_t>(c)].patch &&
      layout.cells[static_cast<size_t>(nb)].type != CellType::Empty)
    return -1;  // another patch whose portals do not meet these
  return p.exits[static_cast<size_t>(x)].partner;
}

bool TileTables::fed(const Layout& layout, int c, int e) const {
  const Patch& p = lib_->patches[static_cast<size_t>(layout.cells[static_cast<size_t>(c)].patch)];
  const Side s = p.entries[static_cast<size_t>(e)].side;
  if (s == Side::Face) return true;
  const PortalJoin* j = in_join(c, s);
  return !j || j->fed(e);
}

TileTables::TableKey TileTables::key_of(int c, int patch, int mask) const {
  TableKey key{patch, mask, -1, -1, -1, -1};
  for (int s = 0; s < 4; ++s) key[static_cast<size_t>(s) + 2] = side_join_[static_cast<size_t>(c) * 4 + static_cast<size_t>(s)];
  return key;
}

std::string TileTables::serve_cell(const Layout& layout, int c, int m) {
  const int patch_index = layout.cells[static_cast<size_t>(c)].patch;
  const Patch& p = lib_->patches[static_cast<size_t>(patch_index)];
  // (words made only on failure: a layout may have a million cells)
  auto where = [&] {
    return cell_words(layout, c) + ", tile '" + p.name + "', open to " + sides_words(m) + " (" + kind_words(m) + ")";
  };
  if (p.kind == PatchKind::Transition && (m & p.open_sides) != p.open_sides)
    return where() + ": " + transition_unmet(layout, c, m);
  if (m == 0)
    return where() + ": no present neighbour meets its portals (the same tile, or a transition tile built from it), "
                   "a character could never leave it";
  if (!((p.complete_masks >> m) & 1)) {
    const std::string why = missing_ways(p, m);
    return where() + ": the tile has no motion for this kind of cell" +
           (why.empty() ? std::string(" (the library marks the kind incomplete)") : ": " + why);
  }
  auto t = table_for(key_of(c, patch_index, m));
  tables_[static_cast<size_t>(c)] = t;
  // Trust, but check: every entry on an open side that a neighbour can
  // reach must have a way out (fed asked only of entries without one).
  for (int e = 0; e < static_cast<int>(p.entries.size()); ++e) {
    if (t->out_begin[static_cast<size_t>(e) + 1] != t->out_begin[static_cast<size_t>(e)]) continue;
    if (!(side_bit(p.entries[static_cast<size_t>(e)].side) & m) || !fed(layout, c, e)) continue;
    return where() + ": entry " + std::to_string(e) + " (from the " + side_word(p.entries[static_cast<size_t>(e)].side) +
             ") has no connection out through " + sides_words(m) +
             (out_join(c, Side::South) || out_join(c, Side::East) || out_join(c, Side::North) || out_join(c, Side::West)
                  ? " (beside another patch only the exits whose crossing it shares lead on)"
                  : "");
  }
  return "";
}

std::string TileTables::transition_unmet(const Layout& layout, int c, int m) const {
  std::string out = "a transition cell needs both of its sides (" + sides_words(lib_->patches[static_cast<size_t>(
      layout.cells[static_cast<size_t>(c)].patch)].open_sides) + ") next to cells whose portals meet its own (the "
      "tiles it was built from, one type on each side)";
  for (int s = 0; s < 4; ++s) {
    const int bit = 1 << s;
    if (!(lib_->patches[static_cast<size_t>(layout.cells[static_cast<size_t>(c)].patch)].open_sides & bit) || (m & bit))
      continue;
    const int nb = nb_[static_cast<size_t>(c) * 4 + static_cast<size_t>(s)];
    out += std::string("; its ") + side_word(static_cast<Side>(s)) + " side meets ";
    if (nb < 0 || layout.cells[static_cast<size_t>(nb)].type == CellType::Empty)
      out += "nothing (an empty cell or the layout's edge)";
    else
      out += "tile '" + lib_->patches[static_cast<size_t>(layout.cells[static_cast<size_t>(nb)].patch)].name +
             "', whose portals there are not the ones this transition was built with";
  }
  return out + ". Turn the transition (name it with its side, e.g. 'walk>run@west') or paint the neighbours";
}

int TileTables::block(const Layout& layout, const std::map<int, std::vector<std::int32_t>>& blocked) {
  int count = 0;
  unblocked_.clear();
  for (const auto& [c, list] : blocked) {
    count += static_cast<int>(list.size());
    unblocked_[c] = tables_[static_cast<size_t>(c)];
    tables_[static_cast<size_t>(c)] =
        make_table(key_of(c, layout.cells[static_cast<size_t>(c)].patch, masks_[static_cast<size_t>(c)]), &list);
  }
  return count;
}

std::shared_ptr<const TileTable> TileTables::table_for(const TableKey& key) {
  auto it = cache_.find(key);
  if (it != cache_.end()) return it->second;
  auto t = make_table(key, nullptr);
  cache_[key] = t;
  return t;
}

std::shared_ptr<const TileTable> TileTables::make_table(const TableKey& key, const std::vector<std::int32_t>* blocked) const {
  const int patch_index = key[0], m = key[1];
  const Patch& p = lib_->patches[static_cast<size_t>(patch_index)];
  auto t = std::make_shared<TileTable>();
  t->patch = patch_index;
  t->mask = m;
  const int entries = static_cast<int>(p.entries.size()), exits = static_cast<int>(p.exits.size());
  // Where exit x leads: its partner in this patch, or through the side's join into the neighbour's.
  auto partner_of = [&](const Portal& x, int xi) -> std::int32_t {
    if (x.side == Side::Face) return -1;
    const int id = key[static_cast<size_t>(x.side) + 2];
    if (id >= 0) return joins_[static_cast<size_t>(id)]->entry_of_exit[static_cast<size_t>(xi)];
    return x.partner >= 0 && x.partner < entries ? x.partner : -1;
  };
  std::vector<std::int32_t> usable, partner;
  for (int k = 0; k < static_cast<int>(p.connections.size()); ++k) {
    const Connection& cn = p.connections[static_cast<size_t>(k)];
    if (!((cn.valid_masks >> m) & 1)) continue;
    if (cn.entry < 0 || cn.entry >= entries || cn.exit < 0 || cn.exit >= exits || cn.sample_count <= 0) continue;
    const Portal& x = p.exits[static_cast<size_t>(cn.exit)];
    const std::int32_t to = partner_of(x, cn.exit);
    if (to < 0) continue;
    if (!(side_bit(x.side) & m) || !(side_bit(p.entries[static_cast<size_t>(cn.entry)].side) & m)) continue;
    if (blocked && std::binary_search(blocked->begin(), blocked->end(), k)) continue;
    partner.push_back(to);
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
  for (size_t u = 0; u < usable.size(); ++u) {
    const int k = usable[u];
    const Connection& cn = p.connections[static_cast<size_t>(k)];
    const Portal& x = p.exits[static_cast<size_t>(cn.exit)];
    ++t->side_count[static_cast<size_t>(cn.entry) * 4 + static_cast<size_t>(x.side)];
    const size_t q = static_cast<size_t>(fo[static_cast<size_t>(cn.entry)]++);
    t->out_conn[q] = k;
    t->out_side[q] = static_cast<std::uint8_t>(x.side);
    t->out_partner[q] = partner[u];
    t->in_conn[static_cast<size_t>(fi[static_cast<size_t>(cn.exit)]++)] = k;
  }
  return t;
}

}  // namespace mp
