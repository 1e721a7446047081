#include "runtime/safety.h"

#include <deque>

#include "runtime/world.h"

namespace mp {

void Safety::compute(const World& w) {
  compute_safe(w);
  if (safe_floor_count_ == 0) return;  // the World refuses such a layout
  compute_dist_safe(w);
  compute_prop_distances(w);
}

void Safety::compute_safe_floor(const World& w) {
  // Floor: the greatest set of walkable tile states that each keep a tile
  // successor in the set (count successors on walkable cells, then peel
  // states whose count drops to 0). Props play no part: a full seat must
  // never leave anybody without a way on.
  std::vector<std::int32_t> count(static_cast<size_t>(w.tile_state_count()), 0);
  std::vector<std::int32_t> work;
  for (int c = 0; c < w.cell_count(); ++c) {
    if (w.effective(c) != CellType::Walkable) continue;
    const TileTable& t = w.table(c);
    const Patch& p = w.patch(c);
    const std::int32_t* nb = w.tiles().neighbours(c);
    int walk_side[4];
    for (int sd = 0; sd < 4; ++sd) {  // open (same tile, or portals that meet) onto a walkable cell
      const int nc = nb[sd];
      walk_side[sd] = nc >= 0 && ((w.mask(c) >> sd) & 1) && w.effective(nc) == CellType::Walkable;
    }
    for (int e = 0; e < static_cast<int>(p.entries.size()); ++e) {
      if (!w.live(c, e)) continue;
      int n = 0;
      for (int sd = 0; sd < 4; ++sd)
        if (walk_side[sd]) n += t.side_count[static_cast<size_t>(e) * 4 + static_cast<size_t>(sd)];
      const int s = w.state(c, e);
      count[static_cast<size_t>(s)] = n;
      safe_[static_cast<size_t>(s)] = 1;
      if (n == 0) work.push_back(s);
    }
  }
  for (int s : work) safe_[static_cast<size_t>(s)] = 0;
  while (!work.empty()) {
    const int s = work.back();
    work.pop_back();
    const int c2 = w.state_cell(s);
    w.for_each_predecessor(c2, s - w.state(c2, 0), [&](int c, int e) {
      const int sp = w.state(c, e);
      if (!safe_[static_cast<size_t>(sp)]) return;
      if (--count[static_cast<size_t>(sp)] == 0) {
        safe_[static_cast<size_t>(sp)] = 0;
        work.push_back(sp);
      }
    });
  }
  safe_floor_count_ = 0;
  for (auto v : safe_) safe_floor_count_ += v;
}

void Safety::compute_safe(const World& w) {
  safe_.assign(static_cast<size_t>(w.state_count()), 0);
  compute_safe_floor(w);
  // Props: a prop state is safe when its moves reach the safe floor
  // (backwards from the safe floor states through prop edges).
  const std::vector<std::int32_t>& in_begin = w.props().in_begin();
  const std::vector<std::int32_t>& in = w.props().in();
  std::vector<std::int32_t> work;
  const int T = w.tile_state_count();
  for (int s = 0; s < T; ++s)
    if (safe_[static_cast<size_t>(s)] && in_begin[static_cast<size_t>(s) + 1] > in_begin[static_cast<size_t>(s)])
      work.push_back(s);
  while (!work.empty()) {
    const int s = work.back();
    work.pop_back();
    for (std::int32_t q = in_begin[static_cast<size_t>(s)]; q < in_begin[static_cast<size_t>(s) + 1]; ++q) {
      const int src = in[static_cast<size_t>(q)];
      if (src < T || safe_[static_cast<size_t>(src)]) continue;
      safe_[static_cast<size_t>(src)] = 1;
      work.push_back(src);
    }
  }
  safe_count_ = 0;
  for (auto v : safe_) safe_count_ += v;
}

void Safety::compute_dist_safe(const World& w) {
  // How many moves a character needs to get back onto safe ground: 0 on
  // safe states; for the (usually few) others, relax d(s) = 1 + min over
  // successors until nothing changes (each pass settles at least one more
  // ring, so passes <= the largest distance). Bridges in are not counted:
  // a prop may be full.
  const int S = w.state_count();
  dist_safe_.assign(static_cast<size_t>(S), kFar);
  std::vector<std::int32_t> unsafe;
  for (int c = 0; c < w.cell_count(); ++c) {
    if (!w.present(c)) continue;
    for (int e = 0; e < static_cast<int>(w.patch(c).entries.size()); ++e) {
      const int s = w.state(c, e);
      if (safe_[static_cast<size_t>(s)]) dist_safe_[static_cast<size_t>(s)] = 0;
      else if (w.live(c, e)) unsafe.push_back(s);
    }
  }
  for (int s = w.tile_state_count(); s < S; ++s) {
    if (safe_[static_cast<size_t>(s)]) dist_safe_[static_cast<size_t>(s)] = 0;
    else unsafe.push_back(s);
  }
  for (bool changed = !unsafe.empty(); changed;) {
    changed = false;
    for (int s : unsafe) {
      std::int32_t best = dist_safe_[static_cast<size_t>(s)];
      w.for_each_move(s, [&](const Move& m, int to) {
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

void Safety::compute_goal(const World& w, int goal) {
  if (goal < 0) {
    dist_goal_.clear();
    return;
  }
  // The flow field of the goal behaviour, shared by every character: BFS
  // backwards from the goal cell's safe states through safe states only
  // (tile connections and prop moves: a row of obstacles can be a route).
  const int S = w.state_count();
  dist_goal_.assign(static_cast<size_t>(S), kFar);
  std::deque<std::int32_t> queue;
  const Patch& p = w.patch(goal);
  for (int e = 0; e < static_cast<int>(p.entries.size()); ++e) {
    const int s = w.state(goal, e);
    if (safe_[static_cast<size_t>(s)]) {
      dist_goal_[static_cast<size_t>(s)] = 0;
      queue.push_back(s);
    }
  }
  const std::vector<std::int32_t>& in_begin = w.props().in_begin();
  const std::vector<std::int32_t>& in = w.props().in();
  const int T = w.tile_state_count();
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
      const int c2 = w.state_cell(s);
      w.for_each_predecessor(c2, s - w.state(c2, 0), [&](int c, int e) { visit(w.state(c, e)); });
    }
    for (std::int32_t q = in_begin[static_cast<size_t>(s)]; q < in_begin[static_cast<size_t>(s) + 1]; ++q)
      visit(in[static_cast<size_t>(q)]);
  }
}

void Safety::compute_prop_distances(const World& w) {
  // Per prop: BFS backwards over safe tile states from the states where a
  // usable bridge into it starts (into a safe prop entry), kPropReach deep.
  const int T = w.tile_state_count();
  const std::vector<std::int32_t>& out_begin = w.props().out_begin();
  const std::vector<PropEdge>& out = w.props().out();
  prop_dist_.assign(static_cast<size_t>(w.prop_count()), {});
  std::vector<std::int32_t> frontier, next;
  for (int i = 0; i < w.prop_count(); ++i) {
    auto& d = prop_dist_[static_cast<size_t>(i)];
    d.assign(static_cast<size_t>(T), kPropFar);
    frontier.clear();
    const int si = w.active_slot(i);
    for (int s = 0; s < T; ++s) {
      if (!safe_[static_cast<size_t>(s)]) continue;
      for (std::int32_t q = out_begin[static_cast<size_t>(s)]; q < out_begin[static_cast<size_t>(s) + 1]; ++q) {
        const PropEdge& e = out[static_cast<size_t>(q)];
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
        const int c2 = w.state_cell(s);
        w.for_each_predecessor(c2, s - w.state(c2, 0), [&](int c, int e) {
          const int sp = w.state(c, e);
          if (!safe_[static_cast<size_t>(sp)] || d[static_cast<size_t>(sp)] != kPropFar) return;
          d[static_cast<size_t>(sp)] = static_cast<std::uint8_t>(depth);
          next.push_back(sp);
        });
      }
      std::swap(frontier, next);
    }
  }
}

}  // namespace mp
