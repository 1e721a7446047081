// libFuzzer target for the BVH reader: any input must either parse into a
// valid database or throw mp::Error; no crash, no sanitizer report, no other
// exception. The input is read twice: in one chunk on one thread, and cut
// into chunks of a few bytes on several threads (the parallel path, which a
// fuzzer's short inputs would otherwise never reach under the 64 KB default);
// the two readings must agree bit for bit, or fail with the same message.
// A successful parse must also survive write -> read.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "common/error.h"
#include "io/bvh.h"

namespace {

// The database, or the message of the mp::Error that refused the text.
struct Reading {
  mp::Database db;
  std::string error;
};

Reading read(std::string_view text, const mp::BvhOptions& options) {
  Reading r;
  try {
    r.db = mp::parse_bvh(text, "fuzz", options);
  } catch (const mp::Error& e) {
    r.error = e.what();
  }
  return r;
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  mp::BvhOptions options;
  options.position_mode = (size & 1) ? mp::PositionMode::Add : mp::PositionMode::Replace;
  options.threads = 1;
  const Reading one = read(text, options);
  mp::BvhOptions chunked = options;
  chunked.threads = 2 + static_cast<int>(size % 3);     // 2 to 4 chunks
  chunked.min_chunk_bytes = 1 + static_cast<std::int64_t>(size / 8 % 32);  // a few bytes each
  const Reading many = read(text, chunked);
  if (one.error != many.error) std::abort();  // both refuse with one message, or neither does
  if (!one.error.empty()) return 0;            // rejected cleanly
  if (!same_bits(one.db.rotations, many.db.rotations) || !same_bits(one.db.translations, many.db.translations))
    std::abort();
  one.db.validate();  // a parsed database is always consistent
  // Round trip: what we write we must read back.
  const std::string again = mp::format_bvh(one.db, 0, one.db.frame_count());
  const mp::Database back = mp::parse_bvh(again, "fuzz-rt", chunked);
  if (back.frame_count() != one.db.frame_count() || !back.skeleton.same_topology(one.db.skeleton)) std::abort();
  return 0;
}
