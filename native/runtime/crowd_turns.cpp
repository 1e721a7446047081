// Turns inside a segment (segment_turns.h; docs/runtime.md "Turns inside a
// segment"): part of planning (crowd.cpp). A character playing a tile
// connection A that reaches one of A's turn points may leave A for
// connection B of the same cell, played from the turn's sample on, when
//   * B leads somewhere better than A now does, by the measure the move
//     was chosen with (from a safe state: into a safe state, then nearer the
//     goal or the prop it heads for; from an unsafe one: nearer safety). A
//     repaint that makes A's exit cell forbidden, or A's exit no longer safe,
//     is the usual cause; a turn never leads out of the safe set, so no
//     turn can leave a character without a continuation;
//   * or B leads somewhere as good and A's rest now comes within the
//     avoidance radius of somebody while B's does not.
// B must be in the cell's current table (valid for its open sides, not
// blocked by a prop) and B's rest must keep the radius. Among those the
// best destination wins, then the nearest pose. When A leads where it may
// not go and every turn meets somebody, the one keeping the most distance
// is taken anyway (an avoidance failure, as in planning). Decisions run in
// character order inside planning, so they are deterministic per seed.
#include <algorithm>
#include <limits>

#include "runtime/crowd.h"

namespace mp {

namespace {

constexpr std::int64_t kNoWay = std::numeric_limits<std::int64_t>::max();

// Whether cell c's current table offers connection `conn` from its entry.
bool in_table(const World& w, int c, int conn) {
  if (!w.has_table(c)) return false;
  const TileTable& t = w.table(c);
  const int e = w.patch(c).connections[static_cast<size_t>(conn)].entry;
  for (std::int32_t q = t.out_begin[static_cast<size_t>(e)]; q < t.out_begin[static_cast<size_t>(e) + 1]; ++q)
    if (t.out_conn[static_cast<size_t>(q)] == conn) return true;
  return false;
}

// The sides of the tile through which a turn from A can pass try_turn's
// filter: those with an exit other than A's that cell a.cell's table plays
// (some connection of the table ends there, so a B through it may be in the
// table) whose destination's value `acceptable` accepts; per such side in
// best[side] the smallest such value (a turn through it leads nowhere
// better). The destination of a tile connection is its exit's (the
// neighbour across the exit's side, the exit's partner entry), so one
// connection per exit tells. A turn through any other side is dropped by
// the filter whatever it is: those sides need no search.
template <class Value, class Acceptable>
int useful_turn_sides(const World& w, const Move& a, Value value, Acceptable acceptable, std::int64_t* best) {
  const TileTable& t = w.table(a.cell);
  const Patch& p = w.patch(a.cell);
  const int own_exit = p.connections[static_cast<size_t>(a.conn)].exit;
  int sides = 0;
  for (int x = 0; x + 1 < static_cast<int>(t.in_begin.size()); ++x) {
    if (x == own_exit || t.in_begin[static_cast<size_t>(x)] == t.in_begin[static_cast<size_t>(x) + 1]) continue;
    Move m = a;
    m.conn = t.in_conn[static_cast<size_t>(t.in_begin[static_cast<size_t>(x)])];
    const std::int64_t v = value(w.destination(m));
    if (!acceptable(v)) continue;
    const int side = static_cast<int>(p.exits[static_cast<size_t>(x)].side) & 3;
    if (!(sides & segment_turn_side_bit(side)) || v < best[side]) best[side] = v;
    sides |= segment_turn_side_bit(side);
  }
  return sides;
}

// The unsearched sides (of `sides`, not in `searched`) with the smallest
// best value, and that value in *v (kNoWay when none are left).
int next_turn_sides(int sides, int searched, const std::int64_t* best, std::int64_t* v) {
  *v = kNoWay;
  int group = 0;
  for (int side = 0; side < 4; ++side) {
    const int bit = segment_turn_side_bit(side);
    if (!(sides & bit) || (searched & bit) || best[side] > *v) continue;
    if (best[side] < *v) group = 0;
    *v = best[side];
    group |= bit;
  }
  return group;
}

}  // namespace

void Crowd::make_turns() {
  // The floor patches the layout (and every style's version of it) plays.
  std::vector<int> used;
  auto add = [&](const World& w) {
    for (const Cell& c : w.layout().cells)
      if (c.patch >= 0 && is_floor_patch(lib_->patches[static_cast<size_t>(c.patch)].kind)) used.push_back(c.patch);
  };
  add(world_);
  for (const World& w : style_worlds_) add(w);
  std::sort(used.begin(), used.end());
  used.erase(std::unique(used.begin(), used.end()), used.end());
  turns_ = std::make_unique<SegmentTurns>(*lib_, used, params_.segment_turn_params);
}

void Crowd::consider_turns(std::int64_t t) {
  for (int k = 0; k < characters(); ++k) {
    const Segment& s = chars_[static_cast<size_t>(k)].seg;
    if (s.move.kind != SegKind::Tile || t >= seg_end_[static_cast<size_t>(k)]) continue;
    if (turns_->is_turn_point(s.move.patch, s.move.conn, static_cast<int>(t - s.start))) try_turn(k, t);
  }
}

bool Crowd::try_turn(int k, std::int64_t t) {
  const World& w = world_of(k);
  Character& ch = chars_[static_cast<size_t>(k)];
  const Move a = ch.seg.move;
  if (w.layout().cells[static_cast<size_t>(a.cell)].patch != a.patch) return false;
  const int s0 = w.state(a.cell, lib_->patches[static_cast<size_t>(a.patch)].connections[static_cast<size_t>(a.conn)].entry);
  const bool safe = w.safe(s0);
  const bool goal = params_.behaviour == Behaviour::Goal && w.goal() >= 0 && safe && w.dist_goal(s0) != World::kFar;
  const int seek = safe && !goal ? ch.seeking : -1;
  // The measure the move was chosen by (gather_options), kNoWay where it may not go.
  auto value = [&](int to) -> std::int64_t {
    if (to < 0) return kNoWay;
    if (!safe) return w.dist_safe(to) >= World::kFar ? kNoWay : w.dist_safe(to);
    if (!w.safe(to)) return kNoWay;
    return goal ? w.dist_goal(to) : seek >= 0 ? w.prop_distance(seek, to) : 0;
  };
  const std::int64_t va = value(w.destination(a));
  const bool avoid = params_.avoidance_radius > 0;
  // Called for: A's way is worse than it could be, or its rest now meets somebody.
  const bool could_improve = va == kNoWay || va > 0;
  const bool a_conflict = avoid && avoidance_.conflicts(w, k, a, ch.seg.start, nullptr, false, t);
  if (!could_improve && !a_conflict) return false;
  struct Candidate {
    std::int64_t value;
    float distance;
    Move move;
    std::int32_t sample;
  };
  // Where a turn could lead somewhere better (or as good, A's rest
  // conflicting): the filter below, by exit; only those sides are searched.
  auto acceptable = [&](std::int64_t vb) { return vb != kNoWay && (vb < va || (vb == va && a_conflict)); };
  std::int64_t side_best[4] = {kNoWay, kNoWay, kNoWay, kNoWay};
  const int sides = w.has_table(a.cell) ? useful_turn_sides(w, a, value, acceptable, side_best) : 0;
  if (sides == 0) return false;
  // Where only a free turn would do (A may go where it leads) and somebody
  // stands so near A now that every turn's B, which stands within the
  // position tolerance of A, already comes within the radius at this frame:
  // every candidate below would conflict, so none is searched.
  if (avoid && va != kNoWay) {
    const SampleSpan sp = w.span(a);
    double ax, ay;  // A's ground point now, as conflicts() places a tile move's samples
    sp.world(sp.samples[t - ch.seg.start], ax, ay);
    const double reach = params_.avoidance_radius - turns_->params().position_tolerance - 1e-6;
    if (avoidance_.someone_within(w, k, a.cell, ax, ay, t, reach)) return false;
  }
  auto take = [&](const Candidate& c) {
    Segment s;
    s.move = c.move;
    s.start = t - c.sample;
    s.skip = c.sample;
    commit(k, s);
    ++stats_.segment_turns;
    if (posing_ && (posed_.empty() || posed_[static_cast<size_t>(k)])) window_[static_cast<size_t>(k)].push_back(s);
    return true;
  };
  // The best destination first, then the nearest pose (then connection and
  // sample, the turn list's order), and the first whose rest is free. The
  // sides are searched in order of the best value they could give: a
  // candidate below every unsearched side's best comes before anything
  // those sides hold, so it is tried (and taken if free) before they are
  // searched; the order tried is the one all sides at once would give.
  const int at = static_cast<int>(t - ch.seg.start);
  std::vector<Candidate> cands;
  size_t tried = 0;
  int searched = 0;
  while (searched != sides) {
    std::int64_t group_value;
    const int group = next_turn_sides(sides, searched, side_best, &group_value);
    searched |= group;
    for (const SegmentTurn& tn : turns_->at(a.patch, a.conn, at, group)) {
      Move m = a;
      m.conn = tn.to_conn;
      if (!in_table(w, a.cell, m.conn)) continue;
      const std::int64_t vb = value(w.destination(m));
      if (!acceptable(vb)) continue;
      cands.push_back({vb, tn.distance, m, tn.to_sample});
    }
    // (Those tried so far all come before anything found since.)
    std::sort(cands.begin() + static_cast<std::ptrdiff_t>(tried), cands.end(), [](const Candidate& x, const Candidate& y) {
      return x.value != y.value ? x.value < y.value
             : x.distance != y.distance ? x.distance < y.distance
             : x.move.conn != y.move.conn ? x.move.conn < y.move.conn : x.sample < y.sample;
    });
    std::int64_t below = kNoWay;  // what the sides still unsearched could give at best
    next_turn_sides(sides, searched, side_best, &below);
    for (; tried < cands.size() && cands[tried].value < below; ++tried)
      if (!avoid || !avoidance_.conflicts(w, k, cands[tried].move, t - cands[tried].sample, nullptr, false, t))
        return take(cands[tried]);
  }
  // Every turn meets somebody. When A leads where it may not go (a cell just
  // painted forbidden, or no way to safety), the forbidden cell outranks a
  // near miss, as in planning when nobody is free: among the turns to the
  // best destination, the one that keeps the most distance, counted as an
  // avoidance failure.
  if (cands.empty() || va != kNoWay) return false;
  const Candidate* pick = nullptr;
  double best_d = -1;
  for (const Candidate& c : cands) {
    if (c.value != cands.front().value) break;
    double d = 0;
    avoidance_.conflicts(w, k, c.move, t - c.sample, &d, false, t);
    if (d > best_d + 1e-9) {
      best_d = d;
      pick = &c;
    }
  }
  ++stats_.avoidance_failures;
  return take(*pick);
}

}  // namespace mp
