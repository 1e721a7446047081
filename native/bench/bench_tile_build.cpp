// Tile build stages without Python: bench_tile_build [--threads N] [--scale S] FILE...
// Loads the takes (resampled to 30 fps), computes the tile's similarity
// once, then builds the 1.6 m walk tile and prints the stage seconds and the
// connection search's counts (build_info), so a profiler sees the native
// symbols. scripts/bench_tiles.py is the user-facing benchmark.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "io/bvh_files.h"
#include "tiles/build_tile.h"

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
  auto t0 = std::chrono::steady_clock::now();
  const mp::SimilarityIndex similar = mp::compute_similarity(db, options.similarity);
  const double sim_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const mp::Library lib = mp::build_tile_with_similarity(db, similar, options, nullptr, sim_s);
  // The report up to the per-source usage (long for many takes).
  const std::string& info = lib.build_info;
  std::printf("%d frames, similarity %.2f s\n%s\n", db.frame_count(), sim_s, info.substr(0, info.find(", \"sources\"")).c_str());
  return 0;
}
