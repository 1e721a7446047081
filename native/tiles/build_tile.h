#pragma once
// The square-tile builder: mocap database -> a Library holding one omni tile
// (PatchKind::Tile) with its tile kinds, and the compact motion it plays.
// Stages (timed and counted in Library::build_info, JSON): similarity,
// ground path, crossings, connections, pruning, assembly.
#include "common/progress.h"
#include "library/patch.h"
#include "motion/database.h"
#include "similarity/similarity.h"
#include "tiles/tile_params.h"

namespace mp {

struct TileBuildOptions {
  TileParams tile;
  // Frame similarity for entry/exit pose matching and jumps. The tile
  // default threshold is looser than the similarity room's (0.15 instead of
  // 0.08 weighted rad): on the Bandai data 0.08 leaves ~110 similar frames
  // per frame and the omni rule then prunes the whole tile away; 0.15 leaves
  // ~1000 and a dense complete tile (docs/tiles.md).
  SimilarityParams similarity = tile_similarity_defaults();

  static SimilarityParams tile_similarity_defaults() {
    SimilarityParams s;
    s.threshold = 0.15;
    return s;
  }
};

// `db` in metres (scale 0.01 for the centimetre files); resampled to
// options.tile.fps when its rate differs by more than 0.01 % (BVH frame
// times like 0.0333333 s are rounded 30 fps). Throws mp::Error on bad parameters
// or data, mp::Cancelled when progress asks to stop.
Library build_tile(const Database& db, const TileBuildOptions& options, Progress* progress = nullptr);

// The same with a precomputed similarity index of `db` (which must then be
// at options.tile.fps already).
Library build_tile_with_similarity(const Database& db, const SimilarityIndex& similar,
                                   const TileBuildOptions& options, Progress* progress = nullptr,
                                   double similarity_seconds = 0.0);

// Throws mp::Error naming the first parameter outside its limits.
void validate_tile_params(const TileParams& p);

}  // namespace mp
