// BVH reader throughput without Python: bench_bvh [--threads N] [--repeat R] FILE...
// Prints MB/s and frames/s per file (best of R parses of the in-memory text,
// so disk and page cache do not count), and "cpu MB/s": the same bytes over
// the process CPU time of the best parse, which a busy machine does not
// stretch (with N threads it is the rate of one core). scripts/bench_bvh.py is the
// user-facing benchmark (it also times Blender's importer).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>
#include <vector>

#include "common/file_io.h"
#include "io/bvh.h"

namespace {

double process_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_nsec) * 1e-9;
}

}  // namespace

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
  std::printf("%-50s %10s %10s %10s %12s\n", "file", "MB", "MB/s", "cpu MB/s", "frames/s");
  for (const std::string& f : files) {
    const std::string text = mp::read_file(f);
    double best = 1e30, best_cpu = 1e30;
    int frames = 0;
    for (int r = 0; r < repeat; ++r) {
      const double c0 = process_cpu_seconds();
      const auto t0 = std::chrono::steady_clock::now();
      const mp::Database db = mp::parse_bvh(text, f, options);
      const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      best = std::min(best, dt);
      best_cpu = std::min(best_cpu, process_cpu_seconds() - c0);
      frames = db.frame_count();
    }
    const std::string name = f.size() > 50 ? "..." + f.substr(f.size() - 47) : f;
    const double mb = static_cast<double>(text.size()) / 1e6;
    std::printf("%-50s %10.2f %10.1f %10.1f %12.0f\n", name.c_str(), mb, mb / best, mb / best_cpu, frames / best);
  }
  return 0;
}
