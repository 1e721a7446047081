// libFuzzer target for the BVH reader: any input must either parse into a
// valid database or throw mp::Error; no crash, no sanitizer report, no other
// exception. A successful parse must also survive write -> read.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "common/error.h"
#include "io/bvh.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  mp::BvhOptions options;
  options.threads = (size & 1) ? 1 : 2;  // both the serial and the threaded path
  options.position_mode = (size & 2) ? mp::PositionMode::Add : mp::PositionMode::Replace;
  mp::Database db;
  try {
    db = mp::parse_bvh(text, "fuzz", options);
  } catch (const mp::Error&) {
    return 0;  // rejected cleanly
  }
  db.validate();  // a parsed database is always consistent
  // Round trip: what we write we must read back.
  const std::string again = mp::format_bvh(db, 0, db.frame_count());
  const mp::Database back = mp::parse_bvh(again, "fuzz-rt", options);
  if (back.frame_count() != db.frame_count() || !back.skeleton.same_topology(db.skeleton)) std::abort();
  return 0;
}
