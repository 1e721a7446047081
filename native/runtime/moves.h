#pragma once
// What a character plays next (a Move: one tile connection, bridge or prop
// patch connection of a World) and a move's root samples placed in the world.
#include <cstdint>

#include "library/patch.h"

namespace mp {

enum class SegKind : std::uint8_t { Tile = 0, BridgeIn = 1, Patch = 2, BridgeOut = 3 };
const char* seg_kind_name(SegKind k);

struct Move {
  SegKind kind = SegKind::Tile;
  std::int32_t cell = -1;   // Tile: its cell; bridges: Bridge::cell; Patch: the cell under the part's centre
  std::int32_t patch = -1;  // Tile, Patch: library patch of the connection; bridges: -1
  std::int32_t conn = -1;   // Tile, Patch: connection index in that patch; bridges: index in the slot's bridges
  std::int32_t slot = -1, part = -1;  // prop moves: World slot and part
};

// A move's root samples placed in the world:
// world (x, y) = (ox, oy) + R(rot) (sample x, y), world yaw = sample yaw + rot.
struct SampleSpan {
  const RootSample* samples = nullptr;
  std::int32_t count = 0;
  double ox = 0, oy = 0;
  float cos_rot = 1, sin_rot = 0, rot = 0;
  void world(const RootSample& s, double& x, double& y) const {
    x = ox + (cos_rot * s.x - sin_rot * s.y);
    y = oy + (sin_rot * s.x + cos_rot * s.y);
  }
};

}  // namespace mp
