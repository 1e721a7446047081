// Tile build stages without Python: bench_tile_build [--threads N] [--scale S] FILE...
// Loads the takes (resampled to 30 fps) and builds the 1.6 m walk tile
// twice: with the similarity of every frame (compute_similarity, then
// build_tile_with_similarity) and as build_tile does, with only the rows the
// connection search reads (compute_similarity_rows). Prints wall and CPU
// seconds of each similarity and build, whether the two libraries are the
// same apart from the build report, and the report of the second (stage
// seconds, counts), so a profiler sees the native symbols.
// scripts/bench_tiles.py is the user-facing benchmark.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>
#include <vector>

#include "io/bvh_files.h"
#include "library/library_file.h"
#include "tiles/build_tile.h"
#include "tiles/connection_search.h"
#include "tiles/ground_path.h"
#include "tiles/portals.h"

namespace {

// Wall and process CPU (all threads) seconds since construction.
struct Stopwatch {
  std::chrono::steady_clock::time_point wall = std::chrono::steady_clock::now();
  std::clock_t cpu = std::clock();
  double wall_s() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall).count(); }
  double cpu_s() const { return static_cast<double>(std::clock() - cpu) / CLOCKS_PER_SEC; }
};

// The library's bytes with the build report left out.
std::string without_report(mp::Library lib) {
  lib.build_info.clear();
  return mp::library_to_bytes(lib);
}

}  // namespace

int main(int argc, char** argv) {
  int threads = 0;
  double scale = 0.01;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--threads" && i + 1 < argc) threads = std::atoi(argv[++i]);
    else if (a == "--scale" && i + 1 < argc) scale = std::atof(argv[++i]);
    else files.push_back(a);
  }
  if (files.empty()) {
    std::fprintf(stderr, "usage: bench_tile_build [--threads N] [--scale S] FILE...\n");
    return 2;
  }
  mp::LoadOptions load;
  load.bvh.scale = scale;
  load.target_fps = 30.0;
  const mp::Database db = mp::load_bvh_files(files, load);
  mp::TileBuildOptions options;
  options.tile.threads = threads;
  options.similarity.threads = threads;
  Stopwatch all_rows;
  const mp::SimilarityIndex similar = mp::compute_similarity(db, options.similarity);
  const double sim_wall = all_rows.wall_s(), sim_cpu = all_rows.cpu_s();
  const mp::Library full = mp::build_tile_with_similarity(db, similar, options, nullptr, sim_wall);
  const double full_wall = all_rows.wall_s(), full_cpu = all_rows.cpu_s();
  std::printf("%d frames\nall rows (%d):   similarity %.2f s wall %.2f s cpu, build %.2f s wall %.2f s cpu\n",
              db.frame_count(), similar.listed_count(), sim_wall, sim_cpu, full_wall, full_cpu);
  Stopwatch some_rows;
  const mp::Library lib = mp::build_tile(db, options);
  const double wall = some_rows.wall_s(), cpu = some_rows.cpu_s();
  std::printf("searched rows: build %.2f s wall %.2f s cpu (similarity in the report below)\n", wall, cpu);
  // The similarity of the searched rows alone, as build_tile computes it
  // (the crossings' frames are those of their symmetric copies too).
  const mp::PortalSet portals = mp::find_crossings(db, mp::ground_path(db), options.tile);
  const std::vector<int> rows = mp::similarity_rows_read(db, portals, options.tile);
  Stopwatch rows_only;
  const mp::SimilarityIndex some = mp::compute_similarity_rows(db, options.similarity, rows);
  std::printf("searched rows (%d): similarity %.2f s wall %.2f s cpu (pairs %.2f s wall)\n", some.listed_count(),
              rows_only.wall_s(), rows_only.cpu_s(), some.stats.seconds_pairs);
  std::printf("all rows: pairs %.2f s wall\n", similar.stats.seconds_pairs);
  const bool same = without_report(full) == without_report(lib);
  std::printf("libraries apart from the report: %s\n", same ? "identical" : "DIFFERENT");
  // The report up to the per-source usage (long for many takes).
  const std::string& info = lib.build_info;
  std::printf("%s\n", info.substr(0, info.find(", \"sources\"")).c_str());
  return same ? 0 : 1;
}
