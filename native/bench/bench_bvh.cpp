// BVH reader throughput without Python: bench_bvh [--threads N] [--repeat R] FILE...
// Prints MB/s and frames/s per file (best of R parses of the in-memory text,
// so disk and page cache do not count). scripts/bench_bvh.py is the
// user-facing benchmark (it also times Blender's importer).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "common/file_io.h"
#include "io/bvh.h"

int main(int argc, char** argv) {
  int threads = 0, repeat = 5;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--threads" && i + 1 < argc) threads = std::atoi(argv[++i]);
    else if (a == "--repeat" && i + 1 < argc) repeat = std::max(1, std::atoi(argv[++i]));
    else files.push_back(a);
  }
  if (files.empty()) {
    std::fprintf(stderr, "usage: bench_bvh [--threads N] [--repeat R] FILE...\n");
    return 2;
  }
  mp::BvhOptions options;
  options.threads = threads;
  std::printf("%-50s %10s %10s %12s\n", "file", "MB", "MB/s", "frames/s");
  for (const std::string& f : files) {
    const std::string text = mp::read_file(f);
    double best = 1e30;
    int frames = 0;
    for (int r = 0; r < repeat; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      const mp::Database db = mp::parse_bvh(text, f, options);
      const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      best = std::min(best, dt);
      frames = db.frame_count();
    }
    const std::string name = f.size() > 50 ? "..." + f.substr(f.size() - 47) : f;
    std::printf("%-50s %10.2f %10.1f %12.0f\n", name.c_str(), text.size() / 1e6, text.size() / 1e6 / best, frames / best);
  }
  return 0;
}
