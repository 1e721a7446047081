// libFuzzer target for the EXR reader (layout maps, bone textures): any bytes
// must either decode into an image whose size matches its header and whose
// pixels are all finite, or throw mp::Error; no crash, no sanitizer report,
// no other exception, no allocation beyond the documented limits.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "common/error.h"
#include "io/exr_image.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  mp::ExrImage im;
  try {
    im = mp::read_exr_bytes(bytes, "fuzz");
  } catch (const mp::Error&) {
    return 0;  // rejected cleanly
  }
  if (im.width <= 0 || im.height <= 0 || im.channels.empty() ||
      im.pixels.size() != static_cast<size_t>(im.width) * static_cast<size_t>(im.height) * im.channels.size())
    std::abort();
  for (float v : im.pixels)
    if (!std::isfinite(v)) std::abort();
  return 0;
}
