#include "common/file_io.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cinttypes>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <random>
#include <vector>

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include "common/error.h"
#include "common/parallel.h"
#include "common/text.h"

namespace mp {
namespace {

namespace fs = std::filesystem;

// A temporary older than this is stale even when its pid is alive (pid reuse).
constexpr std::time_t kStaleSeconds = 24 * 3600;

std::string why() { return std::strerror(errno); }

// A resolved target split into its folder and its name.
struct Target {
  std::string path;
  std::string folder;
  std::string name;
};

Target split(const std::string& resolved) {
  const fs::path p(resolved);
  Target t{resolved, p.parent_path().string(), p.filename().string()};
  if (t.folder.empty()) t.folder = ".";
  return t;
}

std::string temp_prefix(const std::string& name) { return "." + name + ".tmp-"; }

std::string temp_name(const Target& t, const std::string& suffix) {
  std::random_device device;
  const std::uint64_t r = (std::uint64_t(device()) << 32) ^ device();
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016" PRIx64, r);
  return t.folder + "/" + temp_prefix(t.name) + std::to_string(::getpid()) + "-" + hex + suffix;
}

// Checks shared by files and folders: a name, an existing folder to hold it.
Target check_target(const std::string& path, const char* what) {
  if (path.empty()) fail(std::string("cannot write: empty ") + what + " name");
  const Target t = split(resolve_write_target(path));
  if (t.name.empty() || t.name == "." || t.name == "..")
    fail(path + ": cannot write: give a " + what + " name (the path ends in a folder)");
  struct stat st;
  if (::stat(t.folder.c_str(), &st) != 0)
    fail(path + ": cannot write: folder '" + t.folder + "' " +
         (errno == ENOENT ? std::string("does not exist (create it first)") : "is not accessible: " + why()));
  if (!S_ISDIR(st.st_mode)) fail(path + ": cannot write: '" + t.folder + "' is not a folder");
  return t;
}

Target check_file_target(const std::string& path) {
  const Target t = check_target(path, "file");
  struct stat st;
  if (::stat(t.path.c_str(), &st) == 0 && S_ISDIR(st.st_mode))
    fail(path + ": cannot write: it is a folder; give a file name");
  return t;
}

Target check_folder_target(const std::string& path) {
  const Target t = check_target(path, "folder");
  struct stat st;
  if (::stat(t.path.c_str(), &st) == 0 && !S_ISDIR(st.st_mode))
    fail(path + ": cannot write the output folder: a file of that name exists");
  return t;
}

// Permission bits of an existing target (-1: none yet).
int existing_mode(const std::string& path, bool folder) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) return -1;
  if (folder ? !S_ISDIR(st.st_mode) : !S_ISREG(st.st_mode)) return -1;
  return int(st.st_mode & 07777);
}

// The folder entry of a rename is durable only once the folder is fsynced.
void sync_folder(const std::string& folder) {
  const int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  ::fsync(fd);  // best effort: some file systems refuse fsync on folders
  ::close(fd);
}

int open_temp(const Target& t, const std::string& shown, const std::string& suffix, std::string& temp) {
  for (int attempt = 0; attempt < 16; ++attempt) {
    temp = temp_name(t, suffix);
    const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd >= 0) return fd;
    if (errno != EEXIST) fail(shown + ": cannot write into folder '" + t.folder + "': " + why());
  }
  fail(shown + ": cannot create a temporary file in '" + t.folder + "'");
}

bool write_all(int fd, const char* data, std::size_t n) {
  while (n > 0) {
    const ssize_t w = ::write(fd, data, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    data += w;
    n -= std::size_t(w);
  }
  return true;
}

// fsync `fd` (the open temporary), give it the target's permissions, close,
// rename over the target, fsync the folder. Removes the temporary on failure.
void finish_file(int fd, const std::string& temp, const Target& t, const std::string& shown) {
  const int mode = existing_mode(t.path, false);
  bool ok = (mode < 0 || ::fchmod(fd, mode_t(mode)) == 0) && ::fsync(fd) == 0;
  std::string err = ok ? "" : why();
  if (::close(fd) != 0 && ok) {
    ok = false;
    err = why();
  }
  if (ok && std::rename(temp.c_str(), t.path.c_str()) != 0) {
    ok = false;
    err = why();
  }
  if (!ok) {
    ::unlink(temp.c_str());
    fail(shown + ": write failed: " + err);
  }
  sync_folder(t.folder);
}

// `temp` must be one of `t`'s temporaries: commit never renames other files.
void require_own_temp(const std::string& temp, const Target& t, const std::string& shown) {
  const fs::path p(temp);
  const std::string folder = p.parent_path().empty() ? "." : p.parent_path().string();
  std::error_code ec;
  const bool same_folder = fs::equivalent(folder, t.folder, ec);
  if (!same_folder || p.filename().string().rfind(temp_prefix(t.name), 0) != 0)
    fail(shown + ": '" + temp + "' is not a temporary of this target (use reserve_temp_file/folder)");
}

// ".<name>.tmp-<pid>-<16 hex>[suffix]" -> pid, or -1 when `entry` is no temporary of `name`.
long temp_pid(const std::string& entry, const std::string& name) {
  const std::string prefix = temp_prefix(name);
  if (entry.rfind(prefix, 0) != 0) return -1;
  std::size_t k = prefix.size(), digits = 0;
  long pid = 0;
  while (k < entry.size() && entry[k] >= '0' && entry[k] <= '9' && digits < 10) {
    pid = pid * 10 + (entry[k++] - '0');
    ++digits;
  }
  if (digits == 0 || k >= entry.size() || entry[k] != '-' || entry.size() < k + 17) return -1;
  for (std::size_t h = k + 1; h < k + 17; ++h)
    if (!std::isxdigit(static_cast<unsigned char>(entry[h]))) return -1;
  return pid;
}

bool process_alive(long pid) { return pid == ::getpid() || ::kill(pid_t(pid), 0) == 0 || errno == EPERM; }

std::string bytes_text(std::int64_t bytes) {
  return std::to_string(bytes) + " bytes (" + short_number(static_cast<double>(bytes) / 1e9) + " GB)";
}

// A file of `size` bytes (or a pipe that gave more than the limit: size < 0).
[[noreturn]] void fail_too_large(const std::string& path, std::int64_t size, std::int64_t max_bytes) {
  fail(path + ": " + (size >= 0 ? "the file is " + bytes_text(size) + ", more than" : "more bytes than") +
       " the limit of " + bytes_text(max_bytes) +
       " for one input file; split the take into shorter files (or the library into smaller ones)");
}

}  // namespace

std::string read_file(const std::string& path, std::int64_t max_bytes) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) fail(path + ": cannot open for reading: " + std::strerror(errno));
  // A regular file is read into one buffer of its size (growing a string
  // piece by piece cost more than parsing a BVH file); what follows (a file
  // still growing, a pipe) is appended, up to the limit.
  std::string data;
  struct stat st {};
  if (fstat(fileno(f), &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0) {
    if (static_cast<std::int64_t>(st.st_size) > max_bytes) {
      std::fclose(f);
      fail_too_large(path, static_cast<std::int64_t>(st.st_size), max_bytes);
    }
    data.resize(static_cast<size_t>(st.st_size));
    data.resize(std::fread(data.data(), 1, data.size(), f));
  }
  char buffer[1 << 16];
  size_t n;
  while ((n = std::fread(buffer, 1, sizeof buffer, f)) > 0) {
    if (static_cast<std::int64_t>(data.size() + n) > max_bytes) {
      std::fclose(f);
      fail_too_large(path, -1, max_bytes);
    }
    data.append(buffer, n);
  }
  const bool bad = std::ferror(f) != 0;
  std::fclose(f);
  if (bad) fail(path + ": read error");
  return data;
}

namespace {

// [offset, offset + size) of fd into out; false on an error or end of file.
bool pread_all(int fd, char* out, std::size_t size, off_t offset) {
  while (size > 0) {
    const ssize_t n = ::pread(fd, out, size, offset);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    out += n;
    size -= static_cast<std::size_t>(n);
    offset += n;
  }
  return true;
}

constexpr std::size_t kMinParallelReadBytes = std::size_t{1} << 20;  // below, one read() is as fast

struct FdCloser {
  int fd;
  ~FdCloser() {
    if (fd >= 0) ::close(fd);
  }
};

// [0, size) of fd into out in `parts` near-equal parts on as many threads
// (common/parallel.h; fewer when the system has no thread to spare); false
// when a part met an error or the end of the file.
bool pread_parts(int fd, char* out, std::size_t size, int parts) {
  std::vector<char> ok(static_cast<std::size_t>(parts), 0);
  parallel_chunks(size, parts, [&](int part, std::size_t begin, std::size_t end) {
    ok[static_cast<std::size_t>(part)] = pread_all(fd, out + begin, end - begin, static_cast<off_t>(begin));
  });
  return std::find(ok.begin(), ok.end(), 0) == ok.end();
}

}  // namespace

FileBytes read_file_parallel(const std::string& path, int threads, std::int64_t max_bytes) {
  FileBytes out;
  // stat before open: opening a pipe here would take the bytes read_file needs.
  struct stat st {};
  const bool regular = ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
  if (regular && static_cast<std::int64_t>(st.st_size) > max_bytes)
    fail_too_large(path, static_cast<std::int64_t>(st.st_size), max_bytes);
  const std::size_t size = regular ? static_cast<std::size_t>(st.st_size) : 0;
  const int parts = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(std::max(threads, 1)),
                                                           size / kMinParallelReadBytes));
  const FdCloser file{parts >= 2 ? ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK) : -1};
  struct stat opened {};
  if (file.fd >= 0 && ::fstat(file.fd, &opened) == 0 && S_ISREG(opened.st_mode) && opened.st_size == st.st_size) {
    out.buffer_.reset(new char[size]);  // not zeroed: every byte is read into
    out.size_ = size;
    char extra;
    if (pread_parts(file.fd, out.buffer_.get(), size, parts) && ::pread(file.fd, &extra, 1, static_cast<off_t>(size)) == 0)
      return out;
    out.buffer_.reset();  // an error, or the file changed while read: read it whole
    out.size_ = 0;
  }
  out.fallback_ = read_file(path, max_bytes);  // (its errors, its growing-file rule)
  return out;
}

std::string resolve_write_target(const std::string& path) {
  fs::path p(path);
  for (int hop = 0; hop < 40; ++hop) {
    std::error_code ec;
    if (!fs::is_symlink(fs::symlink_status(p, ec))) return p.string();
    const fs::path link = fs::read_symlink(p, ec);
    if (ec) fail(path + ": cannot read the symbolic link: " + ec.message());
    p = link.is_absolute() ? link : p.parent_path() / link;
  }
  fail(path + ": cannot write: too many levels of symbolic links");
}

void check_write_target(const std::string& path, bool folder) {
  if (folder) check_folder_target(path);
  else check_file_target(path);
}

void write_file_atomically(const std::string& path, const std::string& bytes) {
  const Target t = check_file_target(path);
  remove_stale_temps(t.path);
  std::string temp;
  const int fd = open_temp(t, path, "", temp);
  if (!write_all(fd, bytes.data(), bytes.size())) {
    const std::string err = why();
    ::close(fd);
    ::unlink(temp.c_str());
    fail(path + ": write failed: " + err);
  }
  finish_file(fd, temp, t, path);
}

std::string reserve_temp_file(const std::string& target, const std::string& suffix) {
  if (suffix.find('/') != std::string::npos) fail(target + ": a temporary suffix cannot hold '/'");
  const Target t = check_file_target(target);
  remove_stale_temps(t.path);
  std::string temp;
  ::close(open_temp(t, target, suffix, temp));
  return temp;
}

void commit_temp_file(const std::string& temp, const std::string& target) {
  const Target t = check_file_target(target);
  require_own_temp(temp, t, target);
  const int fd = ::open(temp.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    const std::string err = why();
    discard_temp(temp);
    fail(target + ": the writer left no file to commit: " + err);
  }
  finish_file(fd, temp, t, target);
}

void discard_temp(const std::string& temp) {
  std::error_code ec;
  fs::remove_all(temp, ec);
}

std::string reserve_temp_folder(const std::string& target) {
  const Target t = check_folder_target(target);
  remove_stale_temps(t.path);
  const int mode = existing_mode(t.path, true);
  for (int attempt = 0; attempt < 16; ++attempt) {
    const std::string temp = temp_name(t, "");
    if (::mkdir(temp.c_str(), 0777) == 0) {
      if (mode >= 0) ::chmod(temp.c_str(), mode_t(mode));
      return temp;
    }
    if (errno != EEXIST) fail(target + ": cannot write into folder '" + t.folder + "': " + why());
  }
  fail(target + ": cannot create a temporary folder in '" + t.folder + "'");
}

void commit_temp_folder(const std::string& temp, const std::string& target) {
  const Target t = check_folder_target(target);
  require_own_temp(temp, t, target);
  sync_folder(temp);
  struct stat st;
  if (::stat(t.path.c_str(), &st) != 0) {
    if (std::rename(temp.c_str(), t.path.c_str()) != 0) {
      const std::string err = why();
      discard_temp(temp);
      fail(target + ": cannot move the new folder into place: " + err);
    }
    sync_folder(t.folder);
    return;
  }
  // Swap in one step: readers see the old folder or the new one, never a mix
  // and never none; afterwards `temp` names the old folder.
#ifdef RENAME_EXCHANGE
  bool swapped = ::renameat2(AT_FDCWD, temp.c_str(), AT_FDCWD, t.path.c_str(), RENAME_EXCHANGE) == 0;
#else
  bool swapped = false;
#endif
  std::string old = temp;
  if (!swapped) {  // file systems without RENAME_EXCHANGE: old aside, new in, old removed
    old = temp_name(t, "");
    if (std::rename(t.path.c_str(), old.c_str()) != 0 || std::rename(temp.c_str(), t.path.c_str()) != 0) {
      const std::string err = why();
      if (::stat(t.path.c_str(), &st) != 0) std::rename(old.c_str(), t.path.c_str());
      discard_temp(temp);
      fail(target + ": cannot move the new folder into place: " + err);
    }
  }
  sync_folder(t.folder);
  discard_temp(old);
}

int remove_stale_temps(const std::string& target) {
  const Target t = split(resolve_write_target(target));
  std::error_code ec;
  fs::directory_iterator it(t.folder, ec), end;
  int removed = 0;
  const std::time_t now = std::time(nullptr);
  std::vector<fs::path> stale;  // collected first: no removal while iterating
  for (; !ec && it != end; it.increment(ec)) {
    const long pid = temp_pid(it->path().filename().string(), t.name);
    if (pid < 0) continue;
    struct stat st;
    const bool old = ::lstat(it->path().c_str(), &st) == 0 && now - st.st_mtime > kStaleSeconds;
    if (!process_alive(pid) || old) stale.push_back(it->path());
  }
  for (const fs::path& p : stale) {
    std::error_code rm;
    if (fs::remove_all(p, rm) > 0 && !rm) ++removed;
  }
  return removed;
}

}  // namespace mp
