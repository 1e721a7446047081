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
  auto present = [&](int c) { return c >= 0 && effective[static_cast<size_t>(c)] != CellType::Empty; };
  masks_.assign(static_cast<size_t>(n), 0);
  nb_.resize(static_cast<size_t>(n) * 4);
  for (int c = 0; c < n; ++c)
    for (int sd = 0; sd < 4; ++sd) nb_[static_cast<size_t>(c) * 4 + static_cast<size_t>(sd)] = layout.neighbour(c, static_cast<Side>(sd));
  tables_.assign(static_cast<size_t>(n), nullptr);
  int walkable = 0;
  for (int c = 0; c < n; ++c) {
    if (!present(c)) continue;
    if (effective[static_cast<size_t>(c)] == CellType::Walkable) ++walkable;
    int m = 0;
    for (int s = 0; s < 4; ++s) {
      const int nb = layout.neighbour(c, static_cast<Side>(s));
      if (present(nb) && layout.cells[static_cast<size_t>(nb)].patch == layout.cells[static_cast<size_t>(c)].patch)
        m |= 1 << s;
    }
    masks_[static_cast<size_t>(c)] = static_cast<std::uint8_t>(m);
    const std::string problem = serve_cell(layout, c, m);
    if (!problem.empty()) problems.push_back(problem);
  }
  return walkable;
}

std::string TileTables::serve_cell(const Layout& layout, int c, int m) {
  const int patch_index = layout.cells[static_cast<size_t>(c)].patch;
  const Patch& p = lib_->patches[static_cast<size_t>(patch_index)];
  const std::string where = cell_words(layout, c) + ", tile '" + p.name + "', open to " + sides_words(m) + " (" +
                            kind_words(m) + ")";
  if (m == 0) return where + ": no present neighbour with the same tile, a character could never leave it";
  if (!((p.complete_masks >> m) & 1)) {
    const std::string why = missing_ways(p, m);
    return where + ": the tile has no motion for this kind of cell" +
           (why.empty() ? std::string(" (the library marks the kind incomplete)") : ": " + why);
  }
  auto t = table_for(patch_index, m);
  tables_[static_cast<size_t>(c)] = t;
  // Trust, but check: every entry on an open side must have a way out.
  for (int e = 0; e < static_cast<int>(p.entries.size()); ++e) {
    if (!(side_bit(p.entries[static_cast<size_t>(e)].side) & m)) continue;
    if (t->out_begin[static_cast<size_t>(e) + 1] == t->out_begin[static_cast<size_t>(e)])
      return where + ": entry " + std::to_string(e) + " (from the " + side_word(p.entries[static_cast<size_t>(e)].side) +
             ") has no connection out through " + sides_words(m);
  }
  return "";
}

int TileTables::block(const Layout& layout, const std::map<int, std::vector<std::int32_t>>& blocked) {
  int count = 0;
  unblocked_.clear();
  for (const auto& [c, list] : blocked) {
    count += static_cast<int>(list.size());
    unblocked_[c] = tables_[static_cast<size_t>(c)];
    tables_[static_cast<size_t>(c)] = make_table(layout.cells[static_cast<size_t>(c)].patch, masks_[static_cast<size_t>(c)], &list);
  }
  return count;
}

std::shared_ptr<const TileTable> TileTables::table_for(int patch_index, int m) {
  auto key = std::make_pair(patch_index, m);
  auto it = cache_.find(key);
  if (it != cache_.end()) return it->second;
  auto t = make_table(patch_index, m, nullptr);
  cache_[key] = t;
  return t;
}

std::shared_ptr<const TileTable> TileTables::make_table(int patch_index, int m, const std::vector<std::int32_t>* blocked) const {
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

}  // namespace mp
