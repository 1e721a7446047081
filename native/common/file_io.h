#pragma once
// Whole-file reads and atomic writes, shared by every file format.
#include <string>

namespace mp {

// Throws mp::Error "path: cannot open ..." when unreadable.
std::string read_file(const std::string& path);

// Write to "path.tmp-<pid>" in the same folder, flush, then rename over
// `path`: readers see the old file or the new one, never half of it.
void write_file_atomically(const std::string& path, const std::string& bytes);

}  // namespace mp
