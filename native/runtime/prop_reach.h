#pragma once
// Whether anyone can use a placed prop, and if not why, in words
// (docs/props.md "Saying why"): a prop joined to the floor by bridges is
// still out of reach when every bridge into it starts where no character
// walks (an empty or forbidden cell, a closed side, a dead end of the floor
// that is not safe) or ends in a prop entry with no safe way out (every
// bridge out leads onto such ground), or when its use probability is 0.
// Read from a built World (its safe states and prop edges), so `simulate`
// and `check` say the same thing for the same layout.
#include <cstdint>
#include <string>

#include "runtime/world.h"

namespace mp {

struct PropReach {
  // Bridges into the prop by where they start (each bridge counted once, in
  // this order of reasons).
  std::int32_t bridges_in = 0;
  std::int32_t in_usable = 0;        // safe walkable tile state -> safe prop entry
  std::int32_t in_off_floor = 0;     // cell empty or outside the layout
  std::int32_t in_forbidden = 0;     // cell forbidden
  std::int32_t in_closed = 0;        // the tile entry's side does not open to a neighbour
  std::int32_t in_unsafe_floor = 0;  // tile state from which no walk goes on forever
  std::int32_t in_unsafe_entry = 0;  // prop entry with no safe way back to the floor
  // Bridges out of the prop by where they end.
  std::int32_t bridges_out = 0;
  std::int32_t out_usable = 0;       // onto a safe walkable tile state
  std::int32_t out_nowhere = 0;      // cell gone, closed side, another tile beyond
  std::int32_t out_forbidden = 0;
  std::int32_t out_unsafe = 0;
  bool use_probability_zero = false;
  bool usable() const { return in_usable > 0 && !use_probability_zero; }
  // Empty when usable; else one sentence naming the prop and why.
  std::string problem;
  std::string advice;
};

// Layout prop `instance` of `world` (its active placement).
PropReach prop_reach(const World& world, int instance);

}  // namespace mp
