// Integrity of the library file (issue #18): format version 3 seals the
// header with its own CRC, the chunk table must lay the chunks out one after
// another (no repeats, overlaps or gaps; none missing), every single-bit flip
// of a file is an error, and validate_library refuses non-finite skeletons
// and rotations that are not unit quaternions.
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "check.h"
#include "common/error.h"
#include "library/library_binary.h"
#include "library/library_file.h"

using namespace mp;

namespace {

Library two_patch_library() {
  Library lib;
  Joint root;
  root.name = "Hips";
  root.channels = {Channel::Xposition, Channel::Yposition, Channel::Zposition, Channel::Zrotation,
                   Channel::Xrotation, Channel::Yrotation};
  lib.motion.skeleton.joints = {root};
  lib.motion.fps = 30;
  for (int f = 0; f < 4; ++f) {
    const float a = 0.1f * static_cast<float>(f);
    lib.motion.rotations.insert(lib.motion.rotations.end(), {std::cos(a), 0, std::sin(a), 0});
    lib.motion.root_offsets.insert(lib.motion.root_offsets.end(), {0, 0, 0.9f});
  }
  lib.motion.sources = {"a.bvh"};
  for (const char* name : {"tile", "seat"}) {
    Patch p;
    p.name = name;
    p.kind = std::string(name) == "tile" ? PatchKind::Tile : PatchKind::Prop;
    p.size_x = p.size_y = 1.6f;
    p.size_z = 1;
    if (p.kind == PatchKind::Prop) p.solid = {0.4f, 0.4f, 0, 1.2f, 1.2f, 0.5f};
    p.entries.push_back({Side::South, -1, 0.8f, 0.0f, 1.57f, 0, -1});
    p.exits.push_back({Side::North, -1, 0.8f, 1.6f, 1.57f, 3, 0});
    for (int f = 0; f < 4; ++f) p.samples.push_back({f, 0.8f, 0.4f * static_cast<float>(f), 1.57f});
    Connection c;
    c.entry = c.exit = 0;
    c.sample_count = 4;
    p.connections.push_back(c);
    lib.patches.push_back(p);
  }
  lib.build_info = "{}";
  return lib;
}

void put_u32(std::string& b, size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b[at + static_cast<size_t>(i)] = static_cast<char>((v >> (8 * i)) & 0xFF);
}
void put_u64(std::string& b, size_t at, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) b[at + static_cast<size_t>(i)] = static_cast<char>((v >> (8 * i)) & 0xFF);
}
std::uint64_t get_u64(const std::string& b, size_t at) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(static_cast<unsigned char>(b[at + static_cast<size_t>(i)])) << (8 * i);
  return v;
}

// What a forger does: both checksums recomputed after editing (version 3
// seal over bytes 0..27 at 28; version < 3 keeps 0 there).
void reseal(std::string& b, std::uint32_t version) {
  put_u32(b, 8, version);
  put_u32(b, 24, libfile::crc32(b.data() + 32, b.size() - 32));
  put_u32(b, 28, version >= 3 ? libfile::crc32(b.data(), 28) : 0);
}

}  // namespace

TEST(writes_version_4_and_reads_version_3_and_2_layouts) {
  const std::string v4 = library_to_bytes(two_patch_library());
  CHECK(kLibraryFormatVersion == 4 && static_cast<unsigned char>(v4[8]) == 4);
  CHECK(library_from_bytes(v4, "v4.mpl").patches.size() == 2);
  std::string v3 = v4;
  reseal(v3, 3);  // no patch has recipes: the bytes a version 3 reader also takes
  CHECK(library_from_bytes(v3, "v3.mpl").patches.size() == 2);
  std::string v2 = v3;
  reseal(v2, 2);  // the same bytes as a version 2 writer made them
  CHECK(library_from_bytes(v2, "v2.mpl").patches.size() == 2);
  CHECK(std::string(MP_SOURCE_DIR).size() > 0);
  CHECK(load_library(std::string(MP_SOURCE_DIR) + "/tests/data/library_v1.mpl").motion.frame_count() > 0);
}

TEST(every_single_bit_flip_is_an_error) {
  // The header's chunk count was outside every checksum: a flipped bit
  // loaded the library with fewer patches. Now no flip anywhere loads.
  const std::string good = library_to_bytes(two_patch_library());
  int loaded = 0;
  for (size_t byte = 0; byte < good.size(); ++byte)
    for (int bit = 0; bit < 8; ++bit) {
      std::string b = good;
      b[byte] = static_cast<char>(b[byte] ^ (1 << bit));
      try {
        library_from_bytes(b, "flip.mpl");
        ++loaded;
      } catch (const Error& e) {
        if (std::string(e.what()).rfind("flip.mpl", 0) != 0) ++loaded;
      }
    }
  CHECK(loaded == 0);
}

TEST(chunk_count_flip_in_a_version_2_file) {
  // Version 2 has no header seal; the chunk layout still catches a table
  // that lost its last entry (the prop patch) or gained one.
  std::string b = library_to_bytes(two_patch_library());
  reseal(b, 2);
  const std::uint32_t count = static_cast<unsigned char>(b[12]);
  std::string fewer = b;
  put_u32(fewer, 12, count - 1);
  reseal(fewer, 2);
  CHECK_THROWS(library_from_bytes(fewer, "v2.mpl"), "v2.mpl: chunk 0 'INFO': starts at byte");
  std::string more = b;
  put_u32(more, 12, count + 1);
  reseal(more, 2);
  CHECK_THROWS(library_from_bytes(more, "v2.mpl"), "v2.mpl");
}

TEST(repeated_or_overlapping_chunks_are_refused) {
  // Chunk table: header 32 bytes, 24 bytes per entry (tag, flags, offset, size).
  const std::string good = library_to_bytes(two_patch_library());
  const size_t first_patch = 32 + 24 * 4, second_patch = 32 + 24 * 5;
  CHECK(good.compare(first_patch, 4, "PTCH") == 0 && good.compare(second_patch, 4, "PTCH") == 0);
  // The second patch entry points at the first patch's bytes (valid CRCs):
  // the 1,500-fold version of this took 9 s and ~1 GB to load.
  std::string repeat = good;
  put_u64(repeat, second_patch + 8, get_u64(good, first_patch + 8));
  reseal(repeat, 3);
  CHECK_THROWS(library_from_bytes(repeat, "rep.mpl"), "rep.mpl: chunk 5 'PTCH': starts at byte");
  std::string overlap = good;
  put_u64(overlap, second_patch + 8, get_u64(good, second_patch + 8) - 8);
  put_u64(overlap, second_patch + 16, get_u64(good, second_patch + 16) + 8);
  reseal(overlap, 3);
  CHECK_THROWS(library_from_bytes(overlap, "ovl.mpl"), "starts at byte");
  std::string huge = good;
  put_u64(huge, second_patch + 16, std::numeric_limits<std::uint64_t>::max() - 4);
  reseal(huge, 3);
  CHECK_THROWS(library_from_bytes(huge, "big.mpl"), "outside the file");
}

TEST(validate_refuses_non_finite_and_non_unit_data) {
  Library lib = two_patch_library();
  lib.motion.skeleton.joints[0].offset.x() = std::nan("");
  CHECK_THROWS(library_to_bytes(lib), "joint 0 'Hips': offset or End Site is not finite");
  lib = two_patch_library();
  lib.motion.skeleton.joints[0].end_site.z() = std::numeric_limits<double>::infinity();
  CHECK_THROWS(validate_library(lib, "x.mpl"), "x.mpl: joint 0");
  lib = two_patch_library();
  for (int k = 0; k < 4; ++k) lib.motion.rotations[8 + static_cast<size_t>(k)] = 0;
  CHECK_THROWS(validate_library(lib), "rotation of frame 2, joint 0 is not a unit quaternion");
  lib = two_patch_library();
  lib.motion.rotations[4] = 2;
  CHECK_THROWS(validate_library(lib), "frame 1, joint 0 is not a unit");
  lib = two_patch_library();
  lib.motion.rotations[5] = std::nan("");
  CHECK_THROWS(validate_library(lib), "not a unit quaternion");
  lib = two_patch_library();
  lib.motion.rotations[0] *= 1.0002f;  // float rounding of a normalised quaternion is fine
  validate_library(lib);
}
