// Size bounds of the runtime (issue #18): a layout's cells and its planning
// states (cells x tile entries, counted in 64 bits) are bounded before the
// World allocates its tables (1,200 x 1,200 cells of the walk library's 1,880
// entries overflowed the 32-bit state ids: signal 11). EXR maps are read in
// Python (motionpatch/exr_image.py; tests/common/test_exr_image.py).
#include <cmath>
#include <cstdint>
#include <string>

#include "check.h"
#include "common/error.h"
#include "common/limits.h"
#include "runtime/crowd.h"
#include "runtime/world.h"
#include "runtime_synthetic.h"

using namespace mp;

TEST(state_count_is_bounded_before_allocation) {
  // 600 x 600 cells x 4,012 entries = 1.44e9 states > 1e9: the same class as
  // 1,200 x 1,200 x 1,880 (2.7e9 > 2^31), at a size that fails in a moment.
  const Library lib = mp_test::many_entry_library(4000, false);
  CHECK_THROWS(World(lib, mp_test::walkable_grid(600, 600)), "= 1444320000 planning states; the limit is 1000000000");
  // Below the limit the count passes (the tables are then counted in bytes:
  // test_runtime_safety_rows.cpp).
  CHECK(static_cast<std::int64_t>(400) * 400 * 4012 < limits::kMaxWorldStates);
  check_state_count(lib, mp_test::walkable_grid(400, 400));
}

TEST(grid_size_is_bounded_in_64_bits) {
  const Library lib = mp_test::synthetic_library();
  Layout l;
  l.width = 5000;
  l.height = 5000;  // no cells: the size is refused before they are looked at
  CHECK_THROWS(World(lib, l), "5000 x 5000 cells is more than the limit of 16777216 cells");
  l.width = 100000;
  l.height = 100000;  // width * height overflows an int
  CHECK_THROWS(l.validate(lib), "100000 x 100000 cells");
  CHECK_THROWS(check_grid_size(std::int64_t{1} << 40, 2), "more than the limit");
  check_grid_size(4096, 4096);
}

TEST(layout_origin_is_bounded) {  // fuzz_layout: -5e279 m made the float32 output infinite
  const Library lib = mp_test::synthetic_library();
  Layout l = mp_test::walkable_grid(3, 4);
  l.origin_y = -5.106379642992916e+279;
  CHECK_THROWS(World(lib, l), "must be finite and within 100000 m");
  l.origin_y = 2e5;
  CHECK_THROWS(World(lib, l), "must be finite and within 100000 m");
  l.origin_y = -99'999.0;
  World ok(lib, l);
}

TEST(character_count_is_bounded) {
  const Library lib = mp_test::synthetic_library();
  CrowdParams p;
  p.characters = static_cast<int>(limits::kMaxCharacters) + 1;
  CHECK_THROWS(Crowd(lib, mp_test::walkable_grid(3, 3), p), "characters must be from 1 to 1000000");
}

