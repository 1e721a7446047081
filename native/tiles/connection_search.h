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

struct FoundConnection {
  int entry = -1, exit = -1;
  std::vector<PlacedRun> runs;  // played in order; a jump between consecutive runs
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
// joins entry r * n + i and exit ((j / n + r) % 4) * n + j % n.
void add_symmetric_connections(std::vector<FoundConnection>& connections, int base_count, double size);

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
