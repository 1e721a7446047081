#pragma once
// Where two different patches meet across a cell side: which entry of the
// neighbour's patch each exit leads into. Cells of one patch use the exits'
// stored partners; cells of different patches (a walk cell beside a
// walk>run transition cell, docs/runtime.md "Cells of several types") meet
// only where their portals are the same crossing: the same point on the
// shared side, the same heading and the same pose frame (a transition
// tile's portals are copies of its two tiles' own, docs/tiles.md). Tiles of
// unrelated motion share no pose frame, so they never meet.
#include <cstdint>
#include <vector>

#include "library/patch.h"

namespace mp {

struct PortalJoin {
  // Per exit of the first patch: the entry of the second patch it leads
  // into, -1 when none (or the exit is not on the joined side).
  std::vector<std::int32_t> entry_of_exit;
  // Per entry of the second patch, [into_begin[e], into_begin[e + 1]) of
  // into_exits: the first patch's exits leading into it (walking backwards).
  std::vector<std::int32_t> into_begin, into_exits;
  int matches = 0;  // exits that lead somewhere

  bool fed(int entry) const {
    return into_begin[static_cast<size_t>(entry) + 1] > into_begin[static_cast<size_t>(entry)];
  }
};

// The exits of `from` on side `side` matched to the entries of `to` on the
// opposite side (seen from `to`, the crossing point is one cell back).
PortalJoin join_portals(const Patch& from, Side side, const Patch& to);

}  // namespace mp
