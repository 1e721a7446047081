// Tile build stages without Python:
//   bench_tile_build [--threads N] [--scale S] [--rows-only | --search-only [--repeat R]] FILE...
// Loads the takes (resampled to 30 fps) and builds the 1.6 m walk tile
// twice: with the similarity of every frame (compute_similarity, then
// build_tile_with_similarity) and as build_tile does, with only the rows the
// connection search reads (compute_similarity_rows); --rows-only builds
// the second way only (the full similarity of many takes is slow). Prints wall and CPU
// seconds of each similarity and build, whether the two libraries are the
// same apart from the build report, and the report of the second (stage
// seconds, counts), so a profiler sees the native symbols.
// scripts/bench_tiles.py is the user-facing benchmark.
#include <algorithm>
#include <chrono>
#include <cstdint>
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

// FNV-1a, 64 bits.
std::uint64_t fnv1a(const std::string& bytes) {
  std::uint64_t h = 1469598103934665603ull;
  for (const char c : bytes) h = (h ^ static_cast<unsigned char>(c)) * 1099511628211ull;
  return h;
}

template <class T>
void append_bytes(std::string& out, const T& value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof value);
}

// Every field of the connections, in their order.
std::uint64_t connections_digest(const std::vector<mp::FoundConnection>& found) {
  std::string bytes;
  for (const mp::FoundConnection& c : found) {
    for (const double v : {c.length, c.dx, c.dy, c.dyaw, c.cost}) append_bytes(bytes, v);
    for (const int v : {c.entry, c.exit, c.end_frame}) append_bytes(bytes, v);
    for (const mp::PlacedRun& r : c.runs) {
      for (const int v : {r.first, r.count}) append_bytes(bytes, v);
      for (const double v : {r.theta, r.tx, r.ty}) append_bytes(bytes, v);
    }
  }
  return fnv1a(bytes);
}

// The connection search of build_tile alone, `repeat` times.
int search_only(const mp::Database& db, const mp::TileBuildOptions& options, int repeat) {
  const mp::TileParams& p = options.tile;
  const mp::GroundPath path = mp::ground_path(db);
  mp::PortalSet portals = mp::find_crossings(db, path, p);
  const int searched = p.symmetry ? portals.base_count : static_cast<int>(portals.entries.size());
  if (p.symmetry) mp::add_symmetric_copies(portals, p.size);
  const mp::SimilarityIndex similar =
      mp::compute_similarity_rows(db, options.similarity, mp::similarity_rows_read(db, portals, p));
  double best_wall = 1e300, best_cpu = 1e300;
  for (int r = 0; r < repeat; ++r) {
    mp::SearchStats stats;
    Stopwatch watch;
    const std::vector<mp::FoundConnection> found =
        mp::search_connections(path, db, similar, portals, searched, p, &stats);
    best_wall = std::min(best_wall, watch.wall_s());
    best_cpu = std::min(best_cpu, watch.cpu_s());
    if (r == 0)
      std::printf("search: %zu connections, digest %016llx; walks %lld, steps %lld, exit tests %lld, candidates %lld\n",
                  found.size(), static_cast<unsigned long long>(connections_digest(found)),
                  static_cast<long long>(stats.start_frames), static_cast<long long>(stats.steps),
                  static_cast<long long>(stats.exit_tests), static_cast<long long>(stats.candidates));
  }
  std::printf("search: fastest of %d: %.3f s wall, %.3f s cpu\n", repeat, best_wall, best_cpu);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  int threads = 0;
  double scale = 0.01;
  bool rows_only = false, search = false;
  int repeat = 1;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--threads" && i + 1 < argc) threads = std::atoi(argv[++i]);
    else if (a == "--scale" && i + 1 < argc) scale = std::atof(argv[++i]);
    else if (a == "--rows-only") rows_only = true;
    else if (a == "--search-only") search = true;
    else if (a == "--repeat" && i + 1 < argc) repeat = std::max(1, std::atoi(argv[++i]));
    else files.push_back(a);
  }
  if (files.empty()) {
    std::fprintf(stderr, "usage: bench_tile_build [--threads N] [--scale S] [--rows-only | --search-only [--repeat R]] FILE...\n");
    return 2;
  }
  mp::LoadOptions load;
  load.bvh.scale = scale;
  load.target_fps = 30.0;
  const mp::Database db = mp::load_bvh_files(files, load);
  mp::TileBuildOptions options;
  options.tile.threads = threads;
  options.similarity.threads = threads;
  std::printf("%d frames\n", db.frame_count());
  if (search) return search_only(db, options, repeat);
  mp::Library full;
  if (!rows_only) {
    Stopwatch all_rows;
    const mp::SimilarityIndex similar = mp::compute_similarity(db, options.similarity);
    const double sim_wall = all_rows.wall_s(), sim_cpu = all_rows.cpu_s();
    full = mp::build_tile_with_similarity(db, similar, options, nullptr, sim_wall);
    const double full_wall = all_rows.wall_s(), full_cpu = all_rows.cpu_s();
    std::printf("all rows (%d):   similarity %.2f s wall %.2f s cpu, build %.2f s wall %.2f s cpu\n",
                similar.listed_count(), sim_wall, sim_cpu, full_wall, full_cpu);
  }
  Stopwatch some_rows;
  const mp::Library lib = mp::build_tile(db, options);
  const double wall = some_rows.wall_s(), cpu = some_rows.cpu_s();
  std::printf("searched rows: build %.2f s wall %.2f s cpu (similarity in the report below)\n", wall, cpu);
  // The similarity of the searched rows alone, as build_tile computes it
  // (the crossings' frames are those of their symmetric copies too).
  const mp::PortalSet portals = mp::find_crossings(db, mp::ground_path(db), options.tile);
  const std::vector<int> rows = mp::similarity_rows_read(db, portals, options.tile);
  Stopwatch rows_timer;
  const mp::SimilarityIndex some = mp::compute_similarity_rows(db, options.similarity, rows);
  std::printf("searched rows (%d): similarity %.2f s wall %.2f s cpu (pairs %.2f s wall)\n", some.listed_count(),
              rows_timer.wall_s(), rows_timer.cpu_s(), some.stats.seconds_pairs);
  // To compare builds of two versions of the code byte for byte.
  std::printf("library digest (without the report): %016llx\n", static_cast<unsigned long long>(fnv1a(without_report(lib))));
  const bool same = rows_only || without_report(full) == without_report(lib);
  if (!rows_only) std::printf("libraries apart from the report: %s\n", same ? "identical" : "DIFFERENT");
  // The report up to the per-source usage (long for many takes).
  const std::string& info = lib.build_info;
  std::printf("%s\n", info.substr(0, info.find(", \"sources\"")).c_str());
  return same ? 0 : 1;
}
