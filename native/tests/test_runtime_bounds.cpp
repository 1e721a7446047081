// Size bounds of the runtime and of EXR maps (issue #18): a layout's cells
// and its planning states (cells x tile entries, counted in 64 bits) are
// bounded before the World allocates its tables (1,200 x 1,200 cells of the
// walk library's 1,880 entries overflowed the 32-bit state ids: signal 11);
// EXR data windows are bounded by the limits and the file's size, and NaN
// pixels are refused.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <unistd.h>

#include "check.h"
#include "common/error.h"
#include "common/file_io.h"
#include "common/limits.h"
#include "io/exr_image.h"
#include "runtime/crowd.h"
#include "runtime/world.h"
#include "runtime_synthetic.h"

using namespace mp;

namespace {

Layout walkable_grid(int w, int h) {
  Layout l;
  l.width = w;
  l.height = h;
  l.cells.assign(static_cast<size_t>(w) * static_cast<size_t>(h), Cell{CellType::Walkable, 0});
  return l;
}

// The synthetic tile with `extra` more entries (copies of entry 0), like a
// tile library built from a lot of capture.
Library many_entry_library(int extra) {
  Library lib = mp_test::synthetic_library();
  Patch& p = lib.patches[0];
  for (int k = 0; k < extra; ++k) p.entries.push_back(p.entries[0]);
  return lib;
}

std::string temp_path(const char* name) {
  return (std::filesystem::temp_directory_path() / ("mp_test_bounds_" + std::to_string(::getpid()) + name)).string();
}

}  // namespace

TEST(state_count_is_bounded_before_allocation) {
  // 120 x 120 cells x 4,012 entries = 57.8 M states > 50 M: the same class as
  // 1,200 x 1,200 x 1,880 (2.7e9 > 2^31), at a size that fails in a moment.
  const Library lib = many_entry_library(4000);
  CHECK_THROWS(World(lib, walkable_grid(120, 120)), "= 57772800 planning states; the limit is 50000000");
  // Just below the limit the count passes (the tables are then the usual ones).
  CHECK(static_cast<std::int64_t>(100) * 100 * 4012 < limits::kMaxWorldStates);
  check_state_count(lib, walkable_grid(100, 100));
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
  Layout l = walkable_grid(3, 4);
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
  CHECK_THROWS(Crowd(lib, walkable_grid(3, 3), p), "characters must be from 1 to 1000000");
}

TEST(exr_reads_back_and_refuses_nan) {
  ExrImage im;
  im.width = 4;
  im.height = 4;
  im.channels = {"R"};
  im.pixels.assign(16, 1.0f);
  const std::string path = temp_path("map.exr");
  write_exr(path, im);
  const ExrImage back = read_exr(path);
  CHECK(back.width == 4 && back.height == 4 && back.pixels == im.pixels);
  im.pixels[6] = std::nanf("");
  write_exr(path, im);
  CHECK_THROWS(read_exr(path), "pixel (2, 1) channel 'R' is not a finite number");
  std::remove(path.c_str());
}

TEST(exr_data_window_is_bounded_by_the_file) {
  ExrImage im;
  im.width = 4;
  im.height = 4;
  im.channels = {"B", "G", "R"};
  im.pixels.assign(48, 0.5f);
  const std::string path = temp_path("win.exr");
  write_exr(path, im);
  const std::string good = read_file(path);
  std::remove(path.c_str());
  // dataWindow: name, type "box2i", size 16, then i32 xmin, ymin, xmax, ymax.
  const size_t at = good.find(std::string("dataWindow\0box2i\0", 17));
  CHECK(at != std::string::npos);
  const size_t xmax = at + 17 + 4 + 8;
  auto with_xmax = [&](std::int32_t v) {
    std::string b = good;
    for (int i = 0; i < 4; ++i) b[xmax + static_cast<size_t>(i)] = static_cast<char>((static_cast<std::uint32_t>(v) >> (8 * i)) & 0xFF);
    return b;
  };
  CHECK(read_exr_bytes(with_xmax(3), "ok.exr").width == 4);
  // A header claiming 134 M pixels in a file of a few hundred bytes.
  CHECK_THROWS(read_exr_bytes(with_xmax(33554431), "big.exr"), "big.exr: data window 33554432 x 4");
  CHECK_THROWS(read_exr_bytes(with_xmax(60000), "big.exr"), "but the file has");
  // One flipped bit: 4 x 4 became 20 x 4, 8 x 4, or 4 x 3 (a cut image).
  CHECK_THROWS(read_exr_bytes(with_xmax(3 ^ 16), "flip.exr"), "flip.exr: the header describes 20 x 4");
  CHECK_THROWS(read_exr_bytes(with_xmax(3 ^ 4), "flip.exr"), "the header describes 8 x 4 uncompressed pixels");
  std::string lower = good;
  lower[xmax + 4] = static_cast<char>(3 ^ 1);  // ymax 3 -> 2
  CHECK_THROWS(read_exr_bytes(lower, "cut.exr"), "cut.exr: the header describes 4 x 3");
  // xmax - xmin + 1 overflowing an int.
  std::string wide = with_xmax(2147483647);
  for (int i = 0; i < 4; ++i) wide[at + 21 + static_cast<size_t>(i)] = static_cast<char>(i == 3 ? 0x80 : 0);  // xmin = INT_MIN
  CHECK_THROWS(read_exr_bytes(wide, "wide.exr"), "wide.exr");
}
