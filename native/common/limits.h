#pragma once
// Size limits on input, checked before anything is allocated (docs/limits.md
// lists them with the reasons). They keep a lying header or an oversized
// request from exhausting memory and keep every count inside the 32-bit
// indices the runtime tables use; errors state the limit and the size asked.
#include <cstdint>

namespace mp::limits {

// Whole-file reads (common/file_io.cpp: BVH text, library files), checked
// from the file's size before its buffer is allocated (and while a pipe is
// read). The largest database (kMaxJointFrames) is ~2-4 GB of BVH text; a
// 1-hour 120 fps take of 100 joints ~1.5 GB.
inline constexpr std::int64_t kMaxFileBytes = std::int64_t{4} << 30;  // 4 GiB

// BVH (io/bvh_reader.cpp) and databases (motion/database.cpp).
inline constexpr std::int64_t kMaxJoints = 65'536;                // joints of one skeleton
inline constexpr std::int64_t kMaxFrames = 1'000'000'000;         // frames of one take (and never more than its lines)
inline constexpr std::int64_t kMaxJointFrames = 64'000'000;       // frames x joints of one database (~3.6 GB)
inline constexpr double kMinFrameTime = 1e-4;                     // [s] 'Frame Time:' (10,000 fps)
inline constexpr double kMaxFrameTime = 10.0;                     // [s]
inline constexpr double kMaxFps = 10'000.0;                       // resampling target [fps]

// Patch library file (library/library_file.cpp).
inline constexpr std::int64_t kMaxLibraryChunks = 1'000'000;
// Root samples one patch's stored recipes may remake (16 B each: 1.6 GB),
// so a small file cannot ask for an unbounded allocation.
inline constexpr std::int64_t kMaxLibrarySamples = 100'000'000;

// Layouts and crowds (runtime/).
inline constexpr std::int64_t kMaxLayoutCells = 16'777'216;       // width x height (4096 x 4096)
// Planning states: tile states (cells x entries) + prop states; ids are 32-bit.
inline constexpr std::int64_t kMaxWorldStates = 1'000'000'000;
// Bytes of a world's planning tables (per cell, per distinct safety row,
// per state where one is kept: the goal's flow field, prop distances).
inline constexpr std::int64_t kMaxWorldTableBytes = 1'000'000'000;
inline constexpr std::int64_t kMaxCharacters = 1'000'000;
// Layout origin [m]: the crowd's output is float32, which still resolves
// ~1 cm at 100 km (and overflows to infinity past ~3e38).
inline constexpr double kMaxLayoutCoordinate = 100'000.0;

}  // namespace mp::limits
