#pragma once
// Angle wrapping shared by the tile builder and the library's sample
// playback (library/sample_recipe.h), which must agree bit for bit.
#include <cmath>

namespace mp {

// Wrap an angle into (-pi, pi] (exact: std::remainder rounds nothing).
inline double wrap_angle(double a) {
  if (a > -M_PI && a <= M_PI) return a;
  a = std::remainder(a, 2.0 * M_PI);
  return a <= -M_PI ? a + 2.0 * M_PI : a;
}

}  // namespace mp
