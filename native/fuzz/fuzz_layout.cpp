// libFuzzer target for layout construction (the C++ side of a layout: the
// JSON and image forms are parsed in Python, python/motionpatch/crowd_layout.py,
// and reach C++ as this grid). The bytes pick a grid (up to 24 x 24), cell
// types, tile indices (valid, -1 or out of range), a cell size and the
// origin; a World over the synthetic runtime library must either be built,
// or refused with mp::Error; a built one then carries a small crowd for a
// few frames and every output value is finite.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "common/error.h"
#include "runtime/crowd.h"
#include "runtime/world.h"
#include "runtime_synthetic.h"

namespace {

struct Bytes {
  const std::uint8_t* p;
  std::size_t n, at = 0;
  std::uint8_t next() { return at < n ? p[at++] : 0; }
  double number() {  // raw doubles (NaN, infinities) as well as small values
    if (next() & 1) return (next() - 128) * 0.25;
    double v = 0;
    std::uint8_t b[8];
    for (auto& c : b) c = next();
    std::memcpy(&v, b, 8);
    return v;
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const mp::Library lib = mp_test::synthetic_library();
  Bytes in{data, size};
  mp::Layout layout;
  layout.width = 1 + in.next() % 24;
  layout.height = 1 + in.next() % 24;
  layout.origin_x = in.number();
  layout.origin_y = in.number();
  layout.cell_size = (in.next() & 1) ? in.number() : 0.0;
  layout.cells.resize(static_cast<size_t>(layout.width) * static_cast<size_t>(layout.height) - (in.next() == 7 ? 1 : 0));
  for (mp::Cell& c : layout.cells) {
    const std::uint8_t b = in.next();
    c.type = static_cast<mp::CellType>(b % 4);  // 3: an unknown type
    c.patch = (b >> 2) % 8 == 7 ? 5 : 0;          // mostly the tile, sometimes out of range
  }
  try {
    mp::World world(lib, layout);  // validation and every planning table
    mp::CrowdParams params;
    params.characters = 1 + in.next() % 4;
    params.seed = in.next();
    params.threads = 1;
    mp::Crowd crowd(lib, layout, params);
    const int frames = 8, J = lib.motion.skeleton.size();
    std::vector<float> rot(static_cast<size_t>(params.characters) * frames * J * 4), root(static_cast<size_t>(params.characters) * frames * 3);
    crowd.step(frames, rot.data(), root.data());
    for (float v : rot)
      if (!std::isfinite(v)) std::abort();
    for (float v : root)
      if (!std::isfinite(v)) std::abort();
  } catch (const mp::Error&) {
    return 0;  // refused cleanly
  }
  return 0;
}
