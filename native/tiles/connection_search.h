#pragma once
// Connecting motions (docs/technique.md, tiles step 3): for every entry, runs of source
// frames that start at a frame similar to the entry's pose, are placed
// rigidly at the entry, and reach the boundary at a frame similar to some
// exit's pose close enough to that exit to be bent onto it by the linear
// edit, staying inside the tile.
//
// Search, per entry (no scan of frame pairs): the start frames are the
// entry's frame and its similar frames; from each start the run walks
// forward through its take (and, near the take's end, jumps to similar
// frames: a motion-graph transition), keeping the placed path; wherever the
// path is within the allowed edit of the boundary, the exits in the
// perimeter bins around that point are tested (pose similarity from a bit
// set per frame, bins whose bounding box is out of reach skipped whole, then
// position and heading; the edit's cost is bounded before it is computed
// exactly). Every shortcut is exact: the same connections are found. The walk
// stops when the path has left the tile by more than the allowed edit, or
// at the duration limit. Per (entry, exit) pair the cheapest run is kept.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "common/progress.h"
#include "library/sample_recipe.h"
#include "motion/database.h"
#include "similarity/similarity.h"
#include "tiles/ground_path.h"
#include "tiles/portals.h"
#include "tiles/tile_params.h"

namespace mp {

// A stretch of consecutive source frames placed by one rigid 2D transform:
// tile pose = (R(theta) * (x, y) + (tx, ty), yaw + theta).
struct PlacedRun {
  int first = 0, count = 0;  // source frames first .. first + count - 1 are played
  double theta = 0, tx = 0, ty = 0;
};

// The runs of one connection, in order: up to two (one jump, the default
// max_jumps) in place, more on the heap. A build finds about a million
// connections, and a heap block each cost about a tenth of its serial time
// to allocate and free (docs/tiles.md, "Serial stages on all threads").
class PlacedRuns {
 public:
  PlacedRuns() = default;
  PlacedRuns(const std::vector<PlacedRun>& runs) { assign(runs); }  // NOLINT: a vector of runs converts
  PlacedRuns& operator=(const std::vector<PlacedRun>& runs) {
    assign(runs);
    return *this;
  }
  size_t size() const { return count_; }
  bool empty() const { return count_ == 0; }
  PlacedRun* begin() { return count_ <= kInline ? inline_ : more_.data(); }
  PlacedRun* end() { return begin() + count_; }
  const PlacedRun* begin() const { return count_ <= kInline ? inline_ : more_.data(); }
  const PlacedRun* end() const { return begin() + count_; }
  PlacedRun& operator[](size_t i) { return begin()[i]; }
  const PlacedRun& operator[](size_t i) const { return begin()[i]; }
  PlacedRun& back() { return begin()[count_ - 1]; }
  void push_back(const PlacedRun& run) {
    if (count_ < kInline) {
      inline_[count_++] = run;
      return;
    }
    if (count_ == kInline) more_.assign(inline_, inline_ + kInline);
    more_.push_back(run);
    ++count_;
  }

 private:
  static constexpr size_t kInline = 2;
  void assign(const std::vector<PlacedRun>& runs) {
    count_ = runs.size();
    more_.clear();
    if (count_ <= kInline) std::copy(runs.begin(), runs.end(), inline_);
    else more_ = runs;
  }
  PlacedRun inline_[kInline];
  std::vector<PlacedRun> more_;  // all the runs when there are more than kInline
  size_t count_ = 0;
};

struct FoundConnection {
  int entry = -1, exit = -1;
  PlacedRuns runs;  // played in order; a jump between consecutive runs
  int end_frame = -1;           // source frame at the exit crossing (not played)
  double length = 0;            // root arc length entry -> exit [m]
  double dx = 0, dy = 0, dyaw = 0;  // edit at the exit [m, m, rad]
  double cost = 0;              // edit size relative to the tolerances, + jumps
  int jumps() const { return static_cast<int>(runs.size()) - 1; }
};

struct SearchStats {
  std::int64_t start_frames = 0;   // (entry, start frame) walks begun
  std::int64_t steps = 0;          // frames walked
  std::int64_t exit_tests = 0;     // (frame, exit) pairs tested (exits near the path with a similar pose)
  std::int64_t candidates = 0;     // runs that met every test (before keeping one per pair)
};

// The frames whose similarity lists search_connections reads: the pose
// frames of the entries and exits and, when jumps are allowed, the frames
// within jump_window of their take's end (sorted, each once). A similarity
// index of these rows only (compute_similarity_rows) finds the same
// connections as a full one.
std::vector<int> similarity_rows_read(const Database& db, const PortalSet& portals, const TileParams& params);

// Connections of entries [0, entry_limit) to any exit of `portals`;
// per (entry, exit) pair the lowest-cost run. Multi-threaded over entries.
// Throws mp::Error when `similar` lacks a row it reads.
std::vector<FoundConnection> search_connections(const GroundPath& path, const Database& db,
                                                const SimilarityIndex& similar, const PortalSet& portals,
                                                int entry_limit, const TileParams& params,
                                                SearchStats* stats = nullptr, Progress* progress = nullptr);

// The copies of connections (found for the base entries) under the symmetric
// portal copies: connection of entry i, exit j turned by r quarter turns
// joins entry r * n + i and exit ((j / n + r) % 4) * n + j % n. Copy r of
// connection k lands at r * connections.size() + k (the same order on any
// number of threads; 0 = all cores).
void add_symmetric_connections(std::vector<FoundConnection>& connections, int base_count, double size,
                               int threads = 1);

// Copy r (1..3 quarter turns about the tile centre) of `base`, a connection
// of entry base.entry < base_count: the element add_symmetric_connections
// puts at r * n + k for base connection k. Its entry and exit indices are
// symmetric_entry and symmetric_exit of the base's.
FoundConnection symmetric_copy(const FoundConnection& base, int r, int base_count, double size);
inline int symmetric_entry(int entry, int r, int base_count) { return entry + r * base_count; }
inline int symmetric_exit(int exit, int r, int base_count) {
  return ((exit / base_count + r) % 4) * base_count + exit % base_count;
}

// The recipe of one connection's samples (library/sample_recipe.h): its
// runs appended to `runs` (source frames), the edit and the arc length.
SampleRecipe connection_recipe(const FoundConnection& c, std::vector<SampleRun>& runs);

// The ground path as play_recipe reads it (source frames).
GroundView ground_view(const GroundPath& path);

// Root samples of one connection (frames are source frames): the placed
// path with the edit spread linearly in arc length, in the tile frame
// (play_recipe of connection_recipe).
void connection_samples(const FoundConnection& c, const GroundPath& path, std::vector<RootSample>& out);

}  // namespace mp
