#pragma once
// Angle wrapping shared by the tile builder and the library's sample
// playback (library/sample_recipe.h), which must agree bit for bit.
#include <cmath>

namespace mp {

// Wrap an angle into (-pi, pi] (exact: std::remainder rounds nothing).
// Within one turn more either way (|a| up to 3 pi, the angles the builder
// and playback wrap) the remainder by 2 pi is a -/+ 2 pi, and that
// difference is exact too (Sterbenz: 2 pi / 2 <= |a| <= 2 x 2 pi), so the
// shortcut gives std::remainder's bits without its call (2.8 % of a tile
// build's instructions). 3.0 * M_PI is exact (1.5 x 2 pi in binary;
// native/tests/test_angles.cpp checks both against std::remainder).
inline double wrap_angle(double a) {
  if (a > -M_PI && a <= M_PI) return a;
  if (a > M_PI && a <= 3.0 * M_PI) return a - 2.0 * M_PI;
  // Negated so that -2 pi gives -0, as std::remainder does (a zero
  // remainder has the sign of a; -2 pi + 2 pi would be +0).
  if (a > -3.0 * M_PI && a <= -M_PI) return -(-a - 2.0 * M_PI);
  a = std::remainder(a, 2.0 * M_PI);
  return a <= -M_PI ? a + 2.0 * M_PI : a;
}

}  // namespace mp
