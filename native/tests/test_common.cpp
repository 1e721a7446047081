// common/file_io: whole writes (temp beside the target, fsync, rename),
// symlinks written through, permissions kept, clear errors, stale temporaries.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "check.h"
#include "common/error.h"
#include "common/file_io.h"

using namespace mp;
namespace fs = std::filesystem;

namespace {

struct TempDir {
  fs::path dir;
  explicit TempDir(const std::string& name)
      : dir(fs::temp_directory_path() / ("mp_test_common_" + name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  ~TempDir() { fs::remove_all(dir); }
  std::string operator/(const std::string& name) const { return (dir / name).string(); }
  std::vector<std::string> entries() const {
    std::vector<std::string> out;
    for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename().string());
    std::sort(out.begin(), out.end());
    return out;
  }
};

unsigned mode_of(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0 ? unsigned(st.st_mode & 07777) : 0u;
}

// A pid that is not running: a child that has exited and been reaped.
long dead_pid() {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ::waitpid(child, nullptr, 0);
  return long(child);
}

void touch(const std::string& path) { write_file_atomically(path, "x"); }

}  // namespace

TEST(write_new_file_whole_with_umask_mode) {
  TempDir d("new");
  const mode_t mask = ::umask(022);
  ::umask(mask);
  write_file_atomically(d / "a.bin", std::string("hello\0world", 11));
  CHECK(read_file(d / "a.bin") == std::string("hello\0world", 11));
  CHECK(mode_of(d / "a.bin") == (0666u & ~unsigned(mask)));
  CHECK(d.entries() == std::vector<std::string>{"a.bin"});
}

TEST(read_file_reads_whole_files_and_pipes) {
  // Regular files are read in one piece of their size, pipes piece by piece:
  // both give every byte (NULs included), empty files give "".
  TempDir d("read");
  std::string big;
  for (int i = 0; i < (1 << 20) + 12345; ++i) big += static_cast<char>((i * 131) % 256);
  write_file_atomically(d / "big", big);
  CHECK(read_file(d / "big") == big);
  write_file_atomically(d / "empty", "");
  CHECK(read_file(d / "empty").empty());
  CHECK(::mkfifo((d / "fifo").c_str(), 0600) == 0);
  const pid_t child = ::fork();
  if (child == 0) {
    std::FILE* w = std::fopen((d / "fifo").c_str(), "wb");
    const bool ok = w && std::fwrite(big.data(), 1, big.size(), w) == big.size();
    if (w) std::fclose(w);
    ::_exit(ok ? 0 : 1);
  }
  CHECK(read_file(d / "fifo") == big);
  int status = 0;
  ::waitpid(child, &status, 0);
  CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  CHECK_THROWS(read_file(d / "missing"), "cannot open for reading");
}

TEST(read_file_parallel_reads_what_read_file_reads) {
  // Files of 1 MB and more are cut into parts, one thread each, including
  // sizes that do not divide evenly; small files, empty files, pipes and
  // missing files are read_file's (its bytes, its errors).
  TempDir d("read_parallel");
  for (int size : {0, 1000, 1 << 20, 3 * (1 << 20) + 7}) {
    std::string bytes;
    for (int i = 0; i < size; ++i) bytes += static_cast<char>((i * 131 + i / 4096) % 256);
    write_file_atomically(d / "f", bytes);
    for (int threads : {0, 1, 2, 3, 7}) CHECK(read_file_parallel(d / "f", threads).view() == bytes);
  }
  CHECK(::mkfifo((d / "fifo").c_str(), 0600) == 0);
  const pid_t child = ::fork();
  if (child == 0) {
    std::FILE* w = std::fopen((d / "fifo").c_str(), "wb");
    const bool ok = w && std::fputs("through a pipe", w) >= 0;
    if (w) std::fclose(w);
    ::_exit(ok ? 0 : 1);
  }
  CHECK(read_file_parallel(d / "fifo", 2).view() == "through a pipe");
  ::waitpid(child, nullptr, 0);
  CHECK_THROWS(read_file_parallel(d / "missing", 2), "cannot open for reading");
}

TEST(whole_file_reads_refuse_files_over_the_size_limit) {
  // The size is checked before the buffer is allocated, and a pipe is cut
  // off at the limit; the message names the file, both sizes and what to do.
  TempDir d("read_limit");
  const std::string bytes(3 * (1 << 20) + 7, 'b');
  write_file_atomically(d / "f", bytes);
  CHECK(read_file(d / "f", 3 * (1 << 20) + 7) == bytes);
  CHECK(read_file_parallel(d / "f", 2, 3 * (1 << 20) + 7).view() == bytes);
  CHECK_THROWS(read_file(d / "f", 3 * (1 << 20) + 6), "is 3145735 bytes (0.00314574 GB), more than the limit of 3145734");
  CHECK_THROWS(read_file_parallel(d / "f", 2, 1000), "f: the file is 3145735 bytes");
  CHECK_THROWS(read_file_parallel(d / "f", 1, 1000), "split the take into shorter files");
  CHECK(::mkfifo((d / "fifo").c_str(), 0600) == 0);
  const pid_t child = ::fork();
  if (child == 0) {
    std::FILE* w = std::fopen((d / "fifo").c_str(), "wb");
    const bool ok = w && std::fwrite(bytes.data(), 1, bytes.size(), w) == bytes.size();
    if (w) std::fclose(w);
    ::_exit(ok ? 0 : 1);
  }
  CHECK_THROWS(read_file_parallel(d / "fifo", 2, 1 << 20), "more bytes than the limit of 1048576 bytes");
  ::waitpid(child, nullptr, 0);
  // At the default limit: a sparse file one byte over it takes no disk, and
  // is refused from its size alone (reading it would allocate 4 GiB).
  std::FILE* sparse = std::fopen((d / "huge.bvh").c_str(), "wb");
  CHECK(sparse != nullptr && ::ftruncate(::fileno(sparse), static_cast<off_t>(limits::kMaxFileBytes + 1)) == 0);
  if (sparse) std::fclose(sparse);
  CHECK_THROWS(read_file(d / "huge.bvh"), "huge.bvh: the file is 4294967297 bytes (4.29497 GB), more than the limit");
  CHECK_THROWS(read_file_parallel(d / "huge.bvh", 2), "more than the limit of 4294967296 bytes");
}

TEST(existing_permissions_are_kept) {
  TempDir d("mode");
  write_file_atomically(d / "a", "old");
  ::chmod((d / "a").c_str(), 0600);
  write_file_atomically(d / "a", "new");
  CHECK(read_file(d / "a") == "new");
  CHECK(mode_of(d / "a") == 0600u);
  ::chmod((d / "a").c_str(), 0640);
  const std::string temp = reserve_temp_file(d / "a", ".npz");
  write_file_atomically(temp, "ignored");  // a writer filling the path (its own temp is separate)
  commit_temp_file(temp, d / "a");
  CHECK(mode_of(d / "a") == 0640u);
}

TEST(symlinked_target_is_written_through) {
  TempDir d("link");
  fs::create_directories(d.dir / "real");
  write_file_atomically(d / "real/lib.mpl", "old");
  fs::create_symlink("real/lib.mpl", d.dir / "lib.mpl");     // relative link
  fs::create_symlink(d.dir / "lib.mpl", d.dir / "chain.mpl");  // absolute link to a link
  write_file_atomically(d / "chain.mpl", "new");
  CHECK(fs::is_symlink(d.dir / "lib.mpl"));
  CHECK(fs::is_symlink(d.dir / "chain.mpl"));
  CHECK(read_file(d / "real/lib.mpl") == "new");
  CHECK(resolve_write_target(d / "chain.mpl") == (d.dir / "real/lib.mpl").string());
  fs::create_symlink("loop", d.dir / "loop");
  CHECK_THROWS(write_file_atomically(d / "loop", "x"), "symbolic links");
}

TEST(missing_folder_and_folder_target_are_clear_errors) {
  TempDir d("errors");
  const std::string missing = d / "missing/out.mpl";
  CHECK_THROWS(write_file_atomically(missing, "x"), missing + ": cannot write: folder");
  CHECK_THROWS(write_file_atomically(missing, "x"), "does not exist");
  fs::create_directories(d.dir / "sub");
  CHECK_THROWS(write_file_atomically(d / "sub", "x"), "it is a folder");
  CHECK_THROWS(write_file_atomically(d / "sub/", "x"), "give a file name");
  CHECK_THROWS(reserve_temp_file(d / "sub", ""), "it is a folder");
  touch(d / "file");
  CHECK_THROWS(reserve_temp_folder(d / "file"), "a file of that name exists");
  CHECK_THROWS(write_file_atomically(d / "file/x", "x"), "is not a folder");
  // nothing left behind, no message names a temporary
  CHECK(d.entries() == (std::vector<std::string>{"file", "sub"}));
  CHECK(fs::is_empty(d.dir / "sub"));
  try {
    write_file_atomically(d / "sub", "x");
  } catch (const Error& e) {
    CHECK(std::string(e.what()).find(".tmp-") == std::string::npos);
  }
}

TEST(read_only_folder_fails_cleanly) {
  if (::geteuid() == 0) return;  // root writes anywhere
  TempDir d("readonly");
  write_file_atomically(d / "a", "old");
  ::chmod(d.dir.c_str(), 0555);
  CHECK_THROWS(write_file_atomically(d / "a", "new"), "cannot write into folder");
  ::chmod(d.dir.c_str(), 0755);
  CHECK(read_file(d / "a") == "old");
  CHECK(d.entries() == std::vector<std::string>{"a"});
}

TEST(commit_refuses_files_that_are_not_its_temporaries) {
  TempDir d("foreign");
  touch(d / "other");
  CHECK_THROWS(commit_temp_file(d / "other", d / "a"), "is not a temporary of this target");
  CHECK(read_file(d / "other") == "x");
  const std::string temp = reserve_temp_file(d / "a", ".png");
  CHECK(fs::path(temp).filename().string().rfind(".a.tmp-", 0) == 0);
  CHECK(fs::path(temp).extension() == ".png");
  discard_temp(temp);
  CHECK_THROWS(commit_temp_file(temp, d / "a"), "the writer left no file");
  CHECK(d.entries() == std::vector<std::string>{"other"});
}

TEST(stale_temporaries_of_the_target_are_removed_by_the_next_write) {
  TempDir d("stale");
  const std::string dead = std::to_string(dead_pid());
  const std::string live = std::to_string(::getppid());
  const std::string hex = "-0123456789abcdef";
  touch(d / (".a.mpl.tmp-" + dead + hex));                              // killed writer: removed
  touch(d / (".a.mpl.tmp-" + dead + hex + ".npz"));                     // with a suffix: removed
  fs::create_directories(d.dir / (".a.mpl.tmp-" + dead + "-fedcba9876543210"));  // killed folder writer...
  touch(d / (".a.mpl.tmp-" + dead + "-fedcba9876543210/rotations.exr"));         // ...with contents: removed
  touch(d / (".a.mpl.tmp-" + live + hex));                              // a live writer's: kept
  touch(d / (".b.mpl.tmp-" + dead + hex));                              // another target's: kept
  touch(d / (".a.mpl.tmp-" + dead + "-notahexnumber!!"));               // not our pattern: kept
  touch(d / ("a.mpl.tmp-" + dead));                                     // old-style name: kept
  write_file_atomically(d / "a.mpl", "new");
  std::vector<std::string> want = {".a.mpl.tmp-" + dead + "-notahexnumber!!", ".a.mpl.tmp-" + live + hex,
                                   ".b.mpl.tmp-" + dead + hex, "a.mpl", "a.mpl.tmp-" + dead};
  std::sort(want.begin(), want.end());
  CHECK(d.entries() == want);
  CHECK(remove_stale_temps(d / "b.mpl") == 1);
}

TEST(folders_are_swapped_whole) {
  TempDir d("folder");
  const std::string target = d / "tex";
  std::string temp = reserve_temp_folder(target);
  write_file_atomically(temp + "/a.exr", "one");
  write_file_atomically(temp + "/crowd.json", "one");
  commit_temp_folder(temp, target);
  CHECK(read_file(target + "/a.exr") == "one");
  ::chmod(target.c_str(), 0750);
  temp = reserve_temp_folder(target);
  write_file_atomically(temp + "/crowd.json", "two");
  CHECK(read_file(target + "/crowd.json") == "one");  // nothing visible before the commit
  commit_temp_folder(temp, target);
  CHECK(read_file(target + "/crowd.json") == "two");
  CHECK(!fs::exists(target + "/a.exr"));  // the old folder went as a whole
  CHECK(mode_of(target) == 0750u);
  CHECK(d.entries() == std::vector<std::string>{"tex"});
  // through a symlink to the folder: the link stays, its folder is replaced
  fs::create_symlink("tex", d.dir / "link");
  temp = reserve_temp_folder(d / "link");
  write_file_atomically(temp + "/crowd.json", "three");
  commit_temp_folder(temp, d / "link");
  CHECK(fs::is_symlink(d.dir / "link") && read_file(d / "link/crowd.json") == "three");
  CHECK(d.entries() == (std::vector<std::string>{"link", "tex"}));
}
