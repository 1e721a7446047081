#include "runtime/random_walk.h"

#include <chrono>

#include "common/error.h"
#include "runtime/random.h"

namespace mp {

namespace {

// The counters, sized for the world, with its state counts.
RandomWalkStats empty_stats(const World& w) {
  RandomWalkStats st;
  const int P = w.prop_count();
  st.per_patch.assign(w.library().patches.size(), 0);
  st.bridges_in.assign(static_cast<size_t>(P), 0);
  st.bridges_out.assign(static_cast<size_t>(P), 0);
  st.patch_moves.assign(static_cast<size_t>(P), 0);
  st.crossings_forward.assign(static_cast<size_t>(P), 0);
  st.crossings_backward.assign(static_cast<size_t>(P), 0);
  st.tile_states = w.tile_state_count();
  st.prop_states = w.state_count() - w.tile_state_count();
  st.safe_floor_states = w.safe_floor_state_count();
  st.safe_prop_states = w.safe_state_count() - w.safe_floor_state_count();
  st.blocked_connections = w.blocked_connections();
  st.idle_bridges = w.idle_bridges();
  return st;
}

// The safe live entries of walkable cells (the unsafe ones counted).
std::vector<std::int32_t> safe_starts(const World& w, RandomWalkStats& st) {
  std::vector<std::int32_t> starts;
  for (int c = 0; c < w.cell_count(); ++c) {
    if (w.effective(c) != CellType::Walkable) continue;
    for (int e = 0; e < static_cast<int>(w.patch(c).entries.size()); ++e) {
      if (!w.live(c, e)) continue;
      if (w.safe(w.state(c, e))) starts.push_back(w.state(c, e));
      else ++st.unsafe_floor_states;
    }
  }
  require(!starts.empty(), "random walk: the layout has no safe state to start from");
  return starts;
}

// A random safe move out of s: a free prop is taken with its
// use_probability (per prop, in slot order), else a uniform pick among the
// other safe moves. Returns the state it leads to, -1 when there is none.
class MovePicker {
 public:
  int pick(const World& w, int s, SplitMix64& rng, Move& chosen) {
    // Pass 1: count the safe moves (bridges in kept aside: they are rare).
    bridges_.clear();
    bridges_to_.clear();
    std::uint32_t n_plain = 0;
    w.for_each_move(s, [&](const Move& m, int to) {
      if (to < 0 || !w.safe(to)) return;
      if (m.kind == SegKind::BridgeIn) {
        bridges_.push_back(m);
        bridges_to_.push_back(to);
      } else {
        ++n_plain;
      }
    });
    int to = -1;
    for (size_t i = 0; i < bridges_.size() && to < 0;) {
      size_t j = i;
      while (j < bridges_.size() && bridges_[j].slot == bridges_[i].slot) ++j;
      const double p = w.layout().props[static_cast<size_t>(w.slot(bridges_[i].slot).instance)].use_probability;
      if (rng.uniform() < p || n_plain == 0) {
        const size_t q = i + rng.below(static_cast<std::uint32_t>(j - i));
        chosen = bridges_[q];
        to = bridges_to_[q];
      }
      i = j;
    }
    if (to < 0 && n_plain > 0) {
      // Pass 2: the r-th safe move.
      std::uint32_t r = rng.below(n_plain);
      w.for_each_move(s, [&](const Move& m, int t2) {
        if (to >= 0 || t2 < 0 || !w.safe(t2) || m.kind == SegKind::BridgeIn) return;
        if (r-- == 0) {
          chosen = m;
          to = t2;
        }
      });
    }
    return to;
  }

 private:
  std::vector<Move> bridges_;
  std::vector<std::int32_t> bridges_to_;
};

// Counts one transition; entered_part: the part the last bridge in led to (-1 outside props).
void count_move(const World& w, const Move& m, RandomWalkStats& st, int& entered_part) {
  ++st.transitions;
  ++st.moves[static_cast<int>(m.kind)];
  st.frames += w.move_frames(m);
  if (m.kind == SegKind::Tile || m.kind == SegKind::Patch) ++st.per_patch[static_cast<size_t>(m.patch)];
  if (m.kind == SegKind::Tile) return;
  const int inst = w.slot(m.slot).instance;
  if (m.kind == SegKind::BridgeIn) {
    ++st.bridges_in[static_cast<size_t>(inst)];
    entered_part = m.part;
  } else if (m.kind == SegKind::Patch) {
    ++st.patch_moves[static_cast<size_t>(inst)];
  } else {
    ++st.bridges_out[static_cast<size_t>(inst)];
    const int parts = w.part_count(m.slot);
    if (parts > 1 && entered_part == 0 && m.part == parts - 1) ++st.crossings_forward[static_cast<size_t>(inst)];
    if (parts > 1 && entered_part == parts - 1 && m.part == 0) ++st.crossings_backward[static_cast<size_t>(inst)];
    entered_part = -1;
  }
}

}  // namespace

RandomWalkStats random_walk(const World& w, std::int64_t transitions, std::uint64_t seed) {
  require(transitions >= 0, "random walk: transitions must be >= 0");
  const auto t0 = std::chrono::steady_clock::now();
  RandomWalkStats st = empty_stats(w);
  const std::vector<std::int32_t> starts = safe_starts(w, st);
  SplitMix64 rng(seed);
  std::vector<std::uint8_t> seen(static_cast<size_t>(w.state_count()), 0);
  MovePicker picker;
  int s = starts[rng.below(static_cast<std::uint32_t>(starts.size()))];
  int entered_part = -1;
  for (std::int64_t n = 0; n < transitions; ++n) {
    if (!seen[static_cast<size_t>(s)]) {
      seen[static_cast<size_t>(s)] = 1;
      ++st.distinct_states;
    }
    Move chosen;
    const int to = picker.pick(w, s, rng, chosen);
    if (to < 0) {
      ++st.dead_ends;
      s = starts[rng.below(static_cast<std::uint32_t>(starts.size()))];
      entered_part = -1;
      continue;
    }
    count_move(w, chosen, st, entered_part);
    s = to;
  }
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return st;
}

}  // namespace mp
