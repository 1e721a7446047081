#pragma once
// The patch library file (.mpl): one binary file holding a Library
// (library/patch.h). Layout (docs/library_format.md), all little-endian:
//
//   header (32 bytes)  magic "\x89MPL\r\n\x1a\n", u32 format version,
//                      u32 chunk count, u64 payload size, u32 CRC-32 of the
//                      payload (everything after the header), u32 CRC-32 of
//                      header bytes 0..27 (version 3; 0 before)
//   chunk table        per chunk: 4-byte tag, u32 flags, u64 offset (from the
//                      file start), u64 size
//   chunk data         each chunk 8-byte aligned
//
// Chunks: INFO (build_info), SKEL (skeleton), MOTN (fps, rotations,
// root offsets), SRCS (source takes), PTCH (one per patch). Readers skip
// chunk tags they do not know unless the chunk is flagged required (bit 0),
// so later patch kinds and fields add chunks (or record bytes: every record
// table stores its record size, readers take the fields they know and give
// later fields their defaults) without breaking old readers. A format
// version above kLibraryFormatVersion is refused.
//
// Loading validates everything the runtime indexes with (entries, exits,
// partners, connection sample ranges, sample frames, pose frames, enum
// values, finite numbers), so no file can make the runtime read out of
// range: a bad file gives an mp::Error naming the file and the problem.
#include <cstdint>
#include <string>

#include "library/patch.h"

namespace mp {

// 1: first format. 2: patch fields carry the prop solid (Patch::solid);
// version 1 files still load (the solid is derived, library_file.cpp).
// 3: the header's last u32 is the CRC-32 of the header (bytes 0..27), and a
// fifth PTCH table holds Patch::solids (several boxes; older files load with
// none, so solid_boxes() falls back to the one solid).
// 4: tile connections may store their sample recipes (library/sample_recipe.h)
// instead of their samples, over one ground path per library frame (GRND);
// the reader remakes the samples bit for bit.
constexpr std::uint32_t kLibraryFormatVersion = 4;

// Serialise `library` (validated first) and write it atomically.
void save_library(const Library& library, const std::string& path);
// The file's bytes, as save_library writes them.
std::string library_to_bytes(const Library& library);

// Read and validate; throws mp::Error "path: what is wrong".
Library load_library(const std::string& path);
// `source` names the bytes in error messages.
Library library_from_bytes(const std::string& bytes, const std::string& source = "<bytes>");

// Throws mp::Error (prefixed with `source`) when an index is out of range, a
// count is inconsistent, an enum value is unknown or a number is not finite.
void validate_library(const Library& library, const std::string& source = "library");

}  // namespace mp
