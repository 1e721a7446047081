#pragma once
// The layout random walk: one walker on a World's graph (tile connections,
// bridges, patch connections), no synthesis, as `motionpatch check LIB
// --layout LAYOUT --random-walk N` runs it. It follows the crowd's rules
// without the crowd: only moves into safe states, a free prop taken with its
// use_probability where a bridge in starts (capacity does not matter for one
// walker), otherwise a uniform choice. A dead end (a state with no safe move)
// means the safety tables are wrong: it is counted and the walk restarts.
#include <cstdint>
#include <vector>

#include "runtime/world.h"

namespace mp {

struct RandomWalkStats {
  std::int64_t transitions = 0;
  std::int64_t dead_ends = 0;        // must be 0
  std::int64_t frames = 0;           // frames the moves would play
  std::int64_t distinct_states = 0;  // states visited at least once
  std::vector<std::int64_t> per_patch;          // tile and patch connections played, per library patch
  std::vector<std::int64_t> bridges_in, bridges_out, patch_moves;  // per layout prop
  std::vector<std::int64_t> crossings_forward, crossings_backward;  // rows: lower end -> upper end and back, per prop
  std::int64_t moves[4] = {0, 0, 0, 0};         // per SegKind
  int tile_states = 0, safe_floor_states = 0, prop_states = 0, safe_prop_states = 0;
  int unsafe_floor_states = 0;  // live states on walkable cells that are not safe (a prop cut them off)
  int blocked_connections = 0, idle_bridges = 0;
  double seconds = 0;
};

// Throws mp::Error when the world has no safe state to start from.
RandomWalkStats random_walk(const World& world, std::int64_t transitions, std::uint64_t seed);

}  // namespace mp
