#include "runtime/safety.h"

#include <array>
#include <cstring>
#include <deque>
#include <map>
#include <string>
#include <utility>

#include "common/error.h"
#include "common/limits.h"
#include "runtime/world.h"

namespace mp {

namespace {

using RowKey = std::array<std::int64_t, 5>;  // a cell's class, its neighbours' row ids (-1: not read)

// A fixed point on cells, round by round: every active cell's row is
// recomputed from its neighbours' rows of the round before (so cells of
// one neighbourhood class stay alike and share rows), then the neighbours
// of the cells that changed are the next round's active cells (eval
// returns the row unchanged for a cell the fixed point has no row for).
template <class Eval, class Check>
void cell_rounds(const World& w, std::vector<std::int32_t>& row, std::vector<int> active, Eval&& eval,
                 Check&& check) {
  std::vector<std::uint8_t> queued(static_cast<size_t>(w.cell_count()), 0);
  std::vector<std::pair<int, std::int32_t>> changed;
  std::vector<int> next;
  while (!active.empty()) {
    changed.clear();
    for (int c : active) {
      const std::int32_t r = eval(c);
      if (r != row[static_cast<size_t>(c)]) changed.emplace_back(c, r);
    }
    for (const auto& [c, r] : changed) row[static_cast<size_t>(c)] = r;
    check();
    next.clear();
    for (const auto& [c, r] : changed) {
      const std::int32_t* nb = w.tiles().neighbours(c);
      for (int sd = 0; sd < 4; ++sd)
        if (nb[sd] >= 0 && !queued[static_cast<size_t>(nb[sd])]) {
          queued[static_cast<size_t>(nb[sd])] = 1;
          next.push_back(nb[sd]);
        }
    }
    for (int c : next) queued[static_cast<size_t>(c)] = 0;
    std::swap(active, next);
  }
}

// Id of `key` in `ids`, numbering new keys in order.
template <class Key>
std::int32_t class_id(std::map<Key, std::int32_t>& ids, const Key& key) {
  return ids.emplace(key, static_cast<std::int32_t>(ids.size())).first->second;
}

// Per present cell the row of live(c, e) (entry side open and fed), shared
// by cells of one tile, mask and joins.
std::vector<std::int32_t> live_rows(const World& w, RowPool<std::uint8_t>& pool) {
  std::vector<std::int32_t> live(static_cast<size_t>(w.cell_count()), -1);
  std::map<std::array<std::intptr_t, 6>, std::int32_t> memo;
  std::vector<std::uint8_t> row;
  for (int c = 0; c < w.cell_count(); ++c) {
    if (!w.present(c)) continue;
    std::array<std::intptr_t, 6> key{w.layout().cells[static_cast<size_t>(c)].patch, w.mask(c), 0, 0, 0, 0};
    for (int sd = 0; sd < 4; ++sd)
      key[static_cast<size_t>(sd) + 2] = reinterpret_cast<std::intptr_t>(w.tiles().in_join(c, static_cast<Side>(sd)));
    auto it = memo.find(key);
    if (it == memo.end()) {
      row.assign(w.patch(c).entries.size(), 0);
      for (size_t e = 0; e < row.size(); ++e) row[e] = w.live(c, static_cast<int>(e)) ? 1 : 0;
      it = memo.emplace(key, pool.intern(row)).first;
    }
    live[static_cast<size_t>(c)] = it->second;
  }
  return live;
}

}  // namespace

void Safety::compute(const World& w) {
  safe_rows_.clear();
  dist_rows_.clear();
  safe_row_.clear();
  dist_row_.clear();
  safe_row_safe_count_.clear();
  prop_dist_.clear();
  compute_safe_floor(w);
  compute_prop_safe(w);
  if (safe_floor_count_ == 0) return;  // the World refuses such a layout
  compute_dist_safe(w);
  compute_prop_dist_safe(w);
  compute_prop_distances(w);
  safe_rows_.seal();
  dist_rows_.seal();
}

std::int64_t Safety::bytes() const {
  std::int64_t b = safe_rows_.bytes() + dist_rows_.bytes();
  b += static_cast<std::int64_t>((safe_row_.size() + dist_row_.size() + prop_dist_safe_.size() + dist_goal_.size()) * 4 +
                                 prop_safe_.size());
  for (const auto& d : prop_dist_) b += static_cast<std::int64_t>(d.size());
  return b;
}

void Safety::check_bytes(std::int64_t more, const char* what) const {
  const std::int64_t total = bytes() + more;
  if (total > limits::kMaxWorldTableBytes)
    fail("layout: the planning tables need " + std::to_string(total) + " bytes with " + what + " (" +
         std::to_string(safe_rows_.row_count()) + " distinct safety rows of the cells); the limit is " +
         std::to_string(limits::kMaxWorldTableBytes) +
         ". Use a smaller grid, fewer cells unlike their neighbours (holes, forbidden cells, props), no goal on a "
         "huge grid, or a library with fewer entries per tile");
}

void Safety::compute_safe_floor(const World& w) {
  // Floor: the greatest set of live walkable tile states that each keep a
  // tile successor on a walkable cell in the set; successors that are not
  // live count as kept (they are never taken out). Props play no part: a
  // full seat must never leave anybody without a way on. Computed as
  // "support" rows (not live, or still in the set), from all ones down.
  const int n = w.cell_count();
  RowPool<std::uint8_t> live_pool, support;
  const std::vector<std::int32_t> live = live_rows(w, live_pool);
  std::vector<std::int32_t> sup(static_cast<size_t>(n), -1), cls(static_cast<size_t>(n), -1);
  std::vector<std::uint8_t> walk(static_cast<size_t>(n), 0);
  std::map<std::array<std::intptr_t, 3>, std::int32_t> classes;
  std::vector<const TileTable*> class_table;
  std::vector<int> class_walk, class_live, active;
  std::vector<std::uint8_t> row;
  for (int c = 0; c < n; ++c) {
    if (w.effective(c) != CellType::Walkable) continue;
    const std::int32_t* nb = w.tiles().neighbours(c);
    int bits = 0;  // sides open (same tile, or portals that meet) onto a walkable cell
    for (int sd = 0; sd < 4; ++sd)
      if (nb[sd] >= 0 && ((w.mask(c) >> sd) & 1) && w.effective(nb[sd]) == CellType::Walkable) bits |= 1 << sd;
    walk[static_cast<size_t>(c)] = static_cast<std::uint8_t>(bits);
    const std::int32_t k = class_id(
        classes, std::array<std::intptr_t, 3>{reinterpret_cast<std::intptr_t>(&w.table(c)), bits, live[static_cast<size_t>(c)]});
    if (k == static_cast<std::int32_t>(class_table.size())) {
      class_table.push_back(&w.table(c));
      class_walk.push_back(bits);
      class_live.push_back(live[static_cast<size_t>(c)]);
    }
    cls[static_cast<size_t>(c)] = k;
    row.assign(w.patch(c).entries.size(), 1);
    sup[static_cast<size_t>(c)] = support.intern(row);
    active.push_back(c);
  }
  std::map<RowKey, std::int32_t> memo;
  auto eval = [&](int c) {
    const int k = cls[static_cast<size_t>(c)];
    if (k < 0) return sup[static_cast<size_t>(c)];  // not walkable: no row
    const std::int32_t* nb = w.tiles().neighbours(c);
    RowKey key{k, -1, -1, -1, -1};
    for (int sd = 0; sd < 4; ++sd)
      if ((class_walk[static_cast<size_t>(k)] >> sd) & 1) key[static_cast<size_t>(sd) + 1] = sup[static_cast<size_t>(nb[sd])];
    auto it = memo.find(key);
    if (it != memo.end()) return it->second;
    const TileTable& t = *class_table[static_cast<size_t>(k)];
    const std::uint8_t* L = live_pool.row(class_live[static_cast<size_t>(k)]);
    const std::uint8_t* to[4] = {nullptr, nullptr, nullptr, nullptr};
    for (int sd = 0; sd < 4; ++sd)
      if (key[static_cast<size_t>(sd) + 1] >= 0) to[sd] = support.row(static_cast<std::int32_t>(key[static_cast<size_t>(sd) + 1]));
    row.assign(t.out_begin.size() - 1, 0);
    for (size_t e = 0; e < row.size(); ++e) {
      bool kept = !L[e];
      for (std::int32_t q = t.out_begin[e]; q < t.out_begin[e + 1] && !kept; ++q) {
        const std::uint8_t* r = to[t.out_side[static_cast<size_t>(q)]];
        kept = r && r[t.out_partner[static_cast<size_t>(q)]];
      }
      row[e] = kept ? 1 : 0;
    }
    const std::int32_t id = support.intern(row);
    memo.emplace(key, id);
    return id;
  };
  cell_rounds(w, sup, std::move(active), eval, [&] { check_bytes(support.bytes(), "the safe set being computed"); });
  // The safe rows: live and supported (empty for cells that are not walkable).
  safe_rows_.clear();
  safe_row_.assign(static_cast<size_t>(n), -1);
  std::map<std::pair<std::int32_t, std::int32_t>, std::pair<std::int32_t, int>> safe_memo;  // -> row, its count
  safe_floor_count_ = 0;
  for (int c = 0; c < n; ++c) {
    if (!w.present(c)) continue;
    const std::int32_t s = sup[static_cast<size_t>(c)], l = live[static_cast<size_t>(c)];
    auto it = safe_memo.find({s, l});
    if (it == safe_memo.end()) {
      row.assign(w.patch(c).entries.size(), 0);
      int count = 0;
      if (s >= 0)
        for (size_t e = 0; e < row.size(); ++e) {
          row[e] = live_pool.row(l)[e] && support.row(s)[e] ? 1 : 0;
          count += row[e];
        }
      it = safe_memo.emplace(std::make_pair(s, l), std::make_pair(safe_rows_.intern(row), count)).first;
      safe_row_safe_count_.resize(static_cast<size_t>(safe_rows_.row_count()));
      safe_row_safe_count_[static_cast<size_t>(it->second.first)] = count;
    }
    safe_row_[static_cast<size_t>(c)] = it->second.first;
    safe_floor_count_ += it->second.second;
  }
}

void Safety::compute_prop_safe(const World& w) {
  // A prop state is safe when its moves reach the safe floor (backwards
  // from the safe floor states through prop edges).
  const int T = w.tile_state_count();
  prop_safe_.assign(static_cast<size_t>(w.state_count() - T), 0);
  const std::vector<std::int32_t>& in = w.props().in();
  std::vector<std::int32_t> work;
  for (std::int32_t s : w.props().tile_targets())
    if (s >= 0 && w.safe(s)) work.push_back(s);
  int count = 0;
  while (!work.empty()) {
    const int s = work.back();
    work.pop_back();
    const auto [q0, q1] = w.props().in_range(s);
    for (std::int32_t q = q0; q < q1; ++q) {
      const int src = in[static_cast<size_t>(q)];
      if (src < T || prop_safe_[static_cast<size_t>(src - T)]) continue;
      prop_safe_[static_cast<size_t>(src - T)] = 1;
      ++count;
      work.push_back(src);
    }
  }
  safe_count_ = safe_floor_count_ + count;
}

void Safety::compute_dist_safe(const World& w) {
  // How many moves a character needs to get back onto safe ground: 0 on
  // safe states, 1 + the least over its tile connections for the other
  // live states (kFar when none leads there), rounds from kFar down.
  // Bridges in are not counted (a prop may be full), and no other prop
  // move starts on the floor, so the floor's distances need no prop state.
  const int n = w.cell_count();
  RowPool<std::uint8_t> live_pool;
  const std::vector<std::int32_t> live = live_rows(w, live_pool);
  dist_rows_.clear();
  dist_row_.assign(static_cast<size_t>(n), -1);
  std::vector<std::int32_t> cls(static_cast<size_t>(n), -1);
  std::map<std::array<std::intptr_t, 4>, std::int32_t> classes;
  std::vector<std::array<std::intptr_t, 4>> class_key;
  std::vector<std::int32_t> row;
  std::vector<int> active;
  std::map<std::int32_t, std::int32_t> first_rows;
  for (int c = 0; c < n; ++c) {
    if (!w.present(c)) continue;
    const std::int32_t* nb = w.tiles().neighbours(c);
    int present = 0;
    for (int sd = 0; sd < 4; ++sd) present |= w.present(nb[sd]) ? 1 << sd : 0;
    const std::array<std::intptr_t, 4> key{w.has_table(c) ? reinterpret_cast<std::intptr_t>(&w.table(c)) : 0,
                                           safe_row_[static_cast<size_t>(c)], live[static_cast<size_t>(c)], present};
    const std::int32_t k = class_id(classes, key);
    if (k == static_cast<std::int32_t>(class_key.size())) class_key.push_back(key);
    cls[static_cast<size_t>(c)] = k;
    auto first = first_rows.find(safe_row_[static_cast<size_t>(c)]);  // 0 where safe, far elsewhere
    if (first == first_rows.end()) {
      const std::uint8_t* safe = safe_rows_.row(safe_row_[static_cast<size_t>(c)]);
      row.assign(w.patch(c).entries.size(), kFar);
      for (size_t e = 0; e < row.size(); ++e)
        if (safe[e]) row[e] = 0;
      first = first_rows.emplace(safe_row_[static_cast<size_t>(c)], dist_rows_.intern(row)).first;
    }
    dist_row_[static_cast<size_t>(c)] = first->second;
    if (key[0] != 0) active.push_back(c);
  }
  std::map<RowKey, std::int32_t> memo;
  auto eval = [&](int c) {
    const int k = cls[static_cast<size_t>(c)];
    if (k < 0) return dist_row_[static_cast<size_t>(c)];  // not present: no states
    const auto& ck = class_key[static_cast<size_t>(k)];
    if (ck[0] == 0) return dist_row_[static_cast<size_t>(c)];
    const std::int32_t* nb = w.tiles().neighbours(c);
    RowKey key{k, -1, -1, -1, -1};
    for (int sd = 0; sd < 4; ++sd)
      if ((ck[3] >> sd) & 1) key[static_cast<size_t>(sd) + 1] = dist_row_[static_cast<size_t>(nb[sd])];
    auto it = memo.find(key);
    if (it != memo.end()) return it->second;
    const TileTable& t = *reinterpret_cast<const TileTable*>(ck[0]);
    const std::uint8_t* safe = safe_rows_.row(static_cast<std::int32_t>(ck[1]));
    const std::uint8_t* L = live_pool.row(static_cast<std::int32_t>(ck[2]));
    const std::int32_t* to[4] = {nullptr, nullptr, nullptr, nullptr};
    for (int sd = 0; sd < 4; ++sd)
      if (key[static_cast<size_t>(sd) + 1] >= 0) to[sd] = dist_rows_.row(static_cast<std::int32_t>(key[static_cast<size_t>(sd) + 1]));
    row.assign(t.out_begin.size() - 1, kFar);
    for (size_t e = 0; e < row.size(); ++e) {
      if (safe[e]) {
        row[e] = 0;
        continue;
      }
      if (!L[e]) continue;
      for (std::int32_t q = t.out_begin[e]; q < t.out_begin[e + 1]; ++q) {
        const std::int32_t* r = to[t.out_side[static_cast<size_t>(q)]];
        if (!r) continue;
        const std::int32_t d2 = r[t.out_partner[static_cast<size_t>(q)]];
        if (d2 != kFar && d2 + 1 < row[e]) row[e] = d2 + 1;
      }
    }
    const std::int32_t id = dist_rows_.intern(row);
    memo.emplace(key, id);
    return id;
  };
  cell_rounds(w, dist_row_, std::move(active), eval, [&] { check_bytes(0, "the distances to safety"); });
  // Rows of earlier rounds no cell keeps are dropped.
  RowPool<std::int32_t> kept;
  std::map<std::int32_t, std::int32_t> remap;
  for (std::int32_t& id : dist_row_) {
    if (id < 0) continue;
    auto it = remap.find(id);
    if (it == remap.end())
      it = remap.emplace(id, kept.intern(dist_rows_.row(id), dist_rows_.row_size(id))).first;
    id = it->second;
  }
  dist_rows_ = std::move(kept);
}

void Safety::compute_prop_dist_safe(const World& w) {
  // Prop states: relax d(s) = 1 + min over successors (tile states already
  // final) until nothing changes. Bridges in are not counted.
  const int T = w.tile_state_count(), P = w.state_count() - T;
  prop_dist_safe_.assign(static_cast<size_t>(P), kFar);
  std::vector<std::int32_t> unsafe;
  for (int i = 0; i < P; ++i) {
    if (prop_safe_[static_cast<size_t>(i)]) prop_dist_safe_[static_cast<size_t>(i)] = 0;
    else unsafe.push_back(T + i);
  }
  for (bool changed = !unsafe.empty(); changed;) {
    changed = false;
    for (int s : unsafe) {
      std::int32_t& d = prop_dist_safe_[static_cast<size_t>(s - T)];
      std::int32_t best = d;
      w.for_each_move(s, [&](const Move& m, int to) {
        if (to < 0 || m.kind == SegKind::BridgeIn) return;
        const std::int32_t d2 = w.dist_safe(to);
        if (d2 != kFar && d2 + 1 < best) best = d2 + 1;
      });
      if (best < d) {
        d = best;
        changed = true;
      }
    }
  }
}

void Safety::compute_goal(const World& w, int goal) {
  if (goal < 0) {
    dist_goal_.clear();
    dist_goal_.shrink_to_fit();
    return;
  }
  // The flow field of the goal behaviour, shared by every character: BFS
  // backwards from the goal cell's safe states through safe states only
  // (tile connections and prop moves: a row of obstacles can be a route).
  // One value per state: made only when a goal is set.
  const int S = w.state_count();
  check_bytes(static_cast<std::int64_t>(S) * 4 - static_cast<std::int64_t>(dist_goal_.size()) * 4,
              "the goal's flow field (4 bytes per planning state)");
  dist_goal_.assign(static_cast<size_t>(S), kFar);
  std::deque<std::int32_t> queue;
  const Patch& p = w.patch(goal);
  for (int e = 0; e < static_cast<int>(p.entries.size()); ++e) {
    const int s = w.state(goal, e);
    if (w.safe(s)) {
      dist_goal_[static_cast<size_t>(s)] = 0;
      queue.push_back(s);
    }
  }
  const std::vector<std::int32_t>& in = w.props().in();
  const int T = w.tile_state_count();
  while (!queue.empty()) {
    const int s = queue.front();
    queue.pop_front();
    const std::int32_t d = dist_goal_[static_cast<size_t>(s)] + 1;
    auto visit = [&](int sp) {
      if (dist_goal_[static_cast<size_t>(sp)] != kFar || !w.safe(sp)) return;
      dist_goal_[static_cast<size_t>(sp)] = d;
      queue.push_back(sp);
    };
    if (s < T) {
      const int c2 = w.state_cell(s);
      w.for_each_predecessor(c2, s - w.state(c2, 0), [&](int c, int e) { visit(w.state(c, e)); });
    }
    const auto [q0, q1] = w.props().in_range(s);
    for (std::int32_t q = q0; q < q1; ++q) visit(in[static_cast<size_t>(q)]);
  }
}

void Safety::compute_prop_distances(const World& w) {
  // Per prop: BFS backwards over safe tile states from the states where a
  // usable bridge into it starts (into a safe prop entry), kPropReach deep.
  const int T = w.tile_state_count();
  const std::vector<PropEdge>& out = w.props().out();
  prop_dist_.assign(static_cast<size_t>(w.prop_count()), {});
  check_bytes(static_cast<std::int64_t>(T) * w.prop_count(), "the prop distances (a byte per tile state and prop)");
  std::vector<std::int32_t> frontier, next;
  for (int i = 0; i < w.prop_count(); ++i) {
    auto& d = prop_dist_[static_cast<size_t>(i)];
    d.assign(static_cast<size_t>(T), kPropFar);
    frontier.clear();
    const int si = w.active_slot(i);
    for (std::int32_t s : w.props().tile_sources()) {
      if (s < 0 || !w.safe(s)) continue;
      const auto [q0, q1] = w.props().out_range(s);
      for (std::int32_t q = q0; q < q1; ++q) {
        const PropEdge& e = out[static_cast<size_t>(q)];
        if (e.move.kind == SegKind::BridgeIn && e.move.slot == si && w.safe(e.to)) {
          d[static_cast<size_t>(s)] = 0;
          frontier.push_back(s);
          break;
        }
      }
    }
    for (int depth = 1; depth <= kPropReach && !frontier.empty(); ++depth) {
      next.clear();
      for (int s : frontier) {
        const int c2 = w.state_cell(s);
        w.for_each_predecessor(c2, s - w.state(c2, 0), [&](int c, int e) {
          const int sp = w.state(c, e);
          if (d[static_cast<size_t>(sp)] != kPropFar || !w.safe(sp)) return;
          d[static_cast<size_t>(sp)] = static_cast<std::uint8_t>(depth);
          next.push_back(sp);
        });
      }
      std::swap(frontier, next);
    }
  }
}

}  // namespace mp
