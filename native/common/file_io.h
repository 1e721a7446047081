#pragma once
// Whole-file reads and whole writes, shared by every file format and every
// Python writer (docs/files.md). A write never shows half a file: the bytes go
// to a temporary beside the target, are fsynced, and the temporary is renamed
// over the target (then the folder is fsynced).
//
// Temporaries are named ".<target name>.tmp-<pid>-<16 hex digits>[suffix]" so
// they are hidden, recognisable and unique. One left by a killed process is
// removed by the next write to the same target (remove_stale_temps).
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "common/limits.h"

namespace mp {

// Throws mp::Error "path: cannot open ..." when unreadable, and when the file
// (or what a pipe delivers) is more than `max_bytes` (checked from the size
// before anything is allocated; tests pass a small limit).
std::string read_file(const std::string& path, std::int64_t max_bytes = limits::kMaxFileBytes);

// A whole file's bytes, read by up to `threads` threads at once: a regular
// file of 1 MB or more is cut into equal parts, each pread into one buffer
// that is not zeroed first (the page faults and copies are then parallel
// too, which a reader whose parse is parallel needs). Anything else (a
// small file, a pipe, a file whose size changes while read) is read_file's.
// Throws what read_file throws (the size limit too, before allocating).
class FileBytes {
 public:
  std::string_view view() const { return fallback_.empty() ? std::string_view(buffer_.get(), size_) : fallback_; }
  friend FileBytes read_file_parallel(const std::string& path, int threads, std::int64_t max_bytes);

 private:
  std::unique_ptr<char[]> buffer_;
  std::size_t size_ = 0;
  std::string fallback_;
};
FileBytes read_file_parallel(const std::string& path, int threads, std::int64_t max_bytes = limits::kMaxFileBytes);

// Where a write to `path` lands: a symlink (chain) is followed, so its target
// is replaced and the link kept.
std::string resolve_write_target(const std::string& path);

// The checks a write to `path` makes first (its folder exists, the target is
// not a folder, or for `folder` outputs not a file), so a long job can fail
// before it starts. Throws the writer's mp::Error.
void check_write_target(const std::string& path, bool folder = false);

// `bytes` into `path` as one unit. An existing file keeps its permission bits
// (a new one gets 0666 & ~umask); a symlinked target is written through. On any
// error the target is unchanged, the temporary removed, and mp::Error names
// `path` (a missing folder, a folder as target, no permission, a full disk).
void write_file_atomically(const std::string& path, const std::string& bytes);

// For writers that need a path (NumPy, matplotlib): reserve_temp_file checks
// the target, removes its stale temporaries and creates an empty temporary
// beside it (its name ends with `suffix`, e.g. ".npz"); the writer fills it;
// commit_temp_file fsyncs it, applies the target's permissions and renames it
// over `target`. discard_temp removes a temporary file or folder (no error if
// it is gone). commit_temp_file discards the temporary when it fails.
std::string reserve_temp_file(const std::string& target, const std::string& suffix = "");
void commit_temp_file(const std::string& temp, const std::string& target);
void discard_temp(const std::string& temp);

// Multi-file outputs (a folder of textures and their sidecar): fill the
// temporary folder, then commit_temp_folder swaps it with `target` in one
// rename (RENAME_EXCHANGE; plain rename when the target is new) and removes
// the old folder only after the new one is in place.
std::string reserve_temp_folder(const std::string& target);
void commit_temp_folder(const std::string& temp, const std::string& target);

// Temporaries of `target` whose process is gone (or older than a day): removed.
// Returns how many. Never touches other files or a live process's temporary.
int remove_stale_temps(const std::string& target);

}  // namespace mp
