// libFuzzer target for the patch library reader: any bytes must either load
// into a library that passes validate_library or throw mp::Error; no crash,
// no sanitizer report, no other exception (std::bad_alloc included: every
// table is bounded by the file before it is allocated). A loaded library
// must survive save -> load with the same contents.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "common/error.h"
#include "library/library_file.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  mp::Library lib;
  try {
    lib = mp::library_from_bytes(bytes, "fuzz");
  } catch (const mp::Error&) {
    return 0;  // rejected cleanly
  }
  const std::string again = mp::library_to_bytes(lib);
  const mp::Library back = mp::library_from_bytes(again, "fuzz-rt");
  if (back.patches.size() != lib.patches.size() || back.motion.rotations != lib.motion.rotations ||
      back.build_info != lib.build_info || mp::library_to_bytes(back) != again)
    std::abort();
  return 0;
}
