#pragma once
// Float32 OpenEXR images with named channels: the crowd's bone-animation
// textures (docs/runtime.md) and layout maps. Scanline, no compression,
// written atomically (encoded in memory, then write_file_atomically).
#include <string>
#include <vector>

namespace mp {

struct ExrImage {
  int width = 0, height = 0;
  std::vector<std::string> channels;  // e.g. {"R", "G", "B", "A"}
  std::vector<float> pixels;          // height x width x channels, row 0 = top (EXR y = 0)
};

// Channels are stored under their names (OpenEXR keeps them sorted by name;
// readers look them up by name). Extra string attributes go into the header.
void write_exr(const std::string& path, const ExrImage& image,
               const std::vector<std::pair<std::string, std::string>>& attributes = {});

// Every channel converted to float; throws mp::Error naming the file. The
// data window is bounded (docs/limits.md) and checked against the file's
// size before pixels are allocated; NaN or infinite pixel values are refused.
ExrImage read_exr(const std::string& path);
// The same for a file's bytes; `source` names them in messages.
ExrImage read_exr_bytes(const std::string& bytes, const std::string& source);

}  // namespace mp
