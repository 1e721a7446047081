#pragma once
// Small geometry of the square tile [0, size] x [0, size].
#include <algorithm>
#include <cmath>

namespace mp {

// Distance from a point to the tile square when outside, 0 inside [m].
inline double outside_distance(double x, double y, double size) {
  const double dx = std::max({-x, x - size, 0.0}), dy = std::max({-y, y - size, 0.0});
  const double d2 = dx * dx + dy * dy;
  return d2 > 0 ? std::sqrt(d2) : 0.0;  // inside (most calls: every walked frame) without the square root
}

// Distance from a point to the tile boundary (inside or outside) [m].
inline double boundary_distance(double x, double y, double size) {
  const double out = outside_distance(x, y, size);
  if (out > 0) return out;
  return std::min({x, size - x, y, size - y});
}

// Position along the perimeter [0, 4 size) of the boundary point nearest
// (x, y), counter-clockwise from the south-west corner (South runs +X, East
// +Y, North -X, West -Y, as patch.h's Side).
inline double perimeter_coordinate(double x, double y, double size) {
  const double cx = std::clamp(x, 0.0, size), cy = std::clamp(y, 0.0, size);
  const double d[4] = {std::abs(y), std::abs(x - size), std::abs(y - size), std::abs(x)};
  const int side = static_cast<int>(std::min_element(d, d + 4) - d);
  switch (side) {
    case 0: return cx;
    case 1: return size + cy;
    case 2: return 2 * size + (size - cx);
    default: return 3 * size + (size - cy);
  }
}

}  // namespace mp
