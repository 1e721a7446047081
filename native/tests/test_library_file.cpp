// Library file: round trip of a synthetic library, and every truncation of
// its bytes is a clear mp::Error (never a crash).
#include <cmath>

#include "check.h"
#include "common/error.h"
#include "library/library_file.h"

using namespace mp;

namespace {

Library small_library() {
  Library lib;
  Joint root;
  root.name = "Hips";
  root.channels = {Channel::Xposition, Channel::Yposition, Channel::Zposition, Channel::Zrotation,
                   Channel::Xrotation, Channel::Yrotation};
  Joint spine;
  spine.name = "Spine";
  spine.parent = 0;
  spine.offset = Vec3(0, 0.2, 0);
  spine.channels = {Channel::Zrotation, Channel::Xrotation, Channel::Yrotation};
  spine.has_end_site = true;
  spine.end_site = Vec3(0, 0.3, 0);
  lib.motion.skeleton.joints = {root, spine};
  lib.motion.fps = 30;
  const int frames = 5;
  for (int f = 0; f < frames; ++f) {
    for (int j = 0; j < 2; ++j) {
      const float a = 0.1f * static_cast<float>(f + j);
      lib.motion.rotations.insert(lib.motion.rotations.end(), {std::cos(a), std::sin(a), 0, 0});
    }
    lib.motion.root_offsets.insert(lib.motion.root_offsets.end(), {0.01f * static_cast<float>(f), 0, 0.9f});
  }
  lib.motion.sources = {"a.bvh"};
  Patch p;
  p.name = "tile";
  p.motion_type = "walk";
  p.size_x = p.size_y = 1.6f;
  p.entries.push_back({Side::South, -1, 0.8f, 0.0f, 1.57f, 0, -1});
  p.exits.push_back({Side::North, -1, 0.8f, 1.6f, 1.57f, 4, 0});
  for (int f = 0; f < frames; ++f) p.samples.push_back({f, 0.8f, 0.3f * static_cast<float>(f), 1.57f});
  Connection c;
  c.entry = 0;
  c.exit = 0;
  c.sample_count = frames;
  c.valid_masks = 0x8000;
  p.connections.push_back(c);
  p.complete_masks = 0x8000;
  lib.patches.push_back(p);
  lib.build_info = "{}";
  return lib;
}

}  // namespace

TEST(round_trip) {
  const Library lib = small_library();
  const std::string bytes = library_to_bytes(lib);
  const Library back = library_from_bytes(bytes, "mem");
  CHECK(back.motion.rotations == lib.motion.rotations);
  CHECK(back.motion.root_offsets == lib.motion.root_offsets);
  CHECK(back.motion.skeleton.same_topology(lib.motion.skeleton));
  CHECK(back.motion.skeleton.joints[1].has_end_site);
  CHECK(back.patches.size() == 1);
  CHECK(back.patches[0].exits[0].partner == 0);
  CHECK(back.patches[0].connections[0].valid_masks == 0x8000);
  CHECK(library_to_bytes(back) == bytes);
}

TEST(every_truncation_is_an_error) {
  const std::string bytes = library_to_bytes(small_library());
  for (size_t n = 0; n < bytes.size(); ++n) CHECK_THROWS(library_from_bytes(bytes.substr(0, n), "cut.mpl"), "cut.mpl");
}

TEST(newer_version_and_bad_indices) {
  std::string bytes = library_to_bytes(small_library());
  bytes[8] = static_cast<char>(kLibraryFormatVersion + 1);
  CHECK_THROWS(library_from_bytes(bytes, "v3.mpl"), "newer");
  Library lib = small_library();
  lib.patches[0].connections[0].sample_count = 6;
  CHECK_THROWS(library_to_bytes(lib), "outside the 5 samples");
  lib = small_library();
  lib.patches[0].samples[2].frame = 5;
  CHECK_THROWS(library_to_bytes(lib), "frame 5 outside");
}
