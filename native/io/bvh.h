#pragma once
// BVH (Biovision Hierarchy) reading and writing. The reader is strict: any
// malformed input throws mp::Error naming the file, the line and what was
// expected, and no partial database is ever returned.
#include <cstdint>
#include <string>
#include <string_view>

#include "motion/database.h"

namespace mp {

struct BvhOptions {
  double scale = 1.0;  // multiplies every length; 0.01 turns centimetres into metres [> 0]
  PositionMode position_mode = PositionMode::Replace;  // Blender's rule by default
  int threads = 0;     // motion-section parsing threads; 0 = hardware concurrency
  // Frame-line bytes per parsing thread at least [>= 1]: below the default a
  // thread costs more than it saves; tests and the fuzz target set it small
  // so that short texts are cut into several chunks too.
  std::int64_t min_chunk_bytes = 64 * 1024;
};

// Parse BVH text. `source` names the input in error messages and the take.
Database parse_bvh(std::string_view text, const std::string& source, const BvhOptions& options = {});

// Read a file (whole file into memory, then parse_bvh).
Database read_bvh(const std::string& path, const BvhOptions& options = {});

// BVH text for frames [first, first + count) of `db`, with its channel layout
// and position rule; lengths are divided by `scale` (to write back file units).
std::string format_bvh(const Database& db, int first, int count, double scale = 1.0);

// Write one take (or all frames when take < 0) atomically: to a temporary file
// beside `path`, then renamed over it, so a failed write never leaves half a file.
void write_bvh(const Database& db, const std::string& path, int take = -1, double scale = 1.0);

}  // namespace mp
