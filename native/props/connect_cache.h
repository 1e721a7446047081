#pragma once
// What connect_prop (connect.h) keeps between calls, owned by the caller
// (like a navigation query object): the spatial index of each floor tile's
// samples (props/connect_index.h: building it reads and sorts every sample,
// ~0.4 s for the Bandai walk tile) and the joint positions of every library
// frame (props/frame_positions.h, ~20 ms), and per height range of the
// props placed, each frame's joints at those heights (connect_clearance.h
// JointsAtHeights: the blocked pass reads them for every tile sample near
// the prop) and, per tile and height range, the reach class of each index
// record at those heights (reach_classes.h: the blocked pass reads only the
// records that can reach the prop). Nothing is
// process-wide: a caller
// that connects props repeatedly (a World, the layout editor, a benchmark)
// holds one ConnectCache and passes it to every call; a call without one
// builds what it needs and forgets it.
//
// Entries are recognised by their arrays (address and size) and a
// fingerprint of their contents (props/fingerprint.h), so a tile or motion
// replaced by another is never mistaken for the cached one; one edited in
// place under the same arrays must call clear(). Not thread-safe: one cache
// per thread (or a lock around it), as a query object.
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "library/patch.h"
#include "props/connect_clearance.h"
#include "props/connect_index.h"
#include "props/frame_positions.h"
#include "props/reach_classes.h"

namespace mp::props {

class ConnectCache {
 public:
  // Tiles kept (a layout uses one or two; ~80 MB each for the Bandai walk
  // tile): the least recently used is dropped beyond this.
  static constexpr size_t kTileEntries = 2;

  // The index of `tile`, built on first use.
  std::shared_ptr<const TileIndex> tile_index(const Patch& tile);
  // The joint-position table of `motion` (one motion kept).
  std::shared_ptr<const FramePositions> frame_positions(const LibraryMotion& motion);
  // Height ranges kept (one per kind of prop a layout places; a few MB each
  // for the Bandai walk library): the least recently used is dropped beyond this.
  static constexpr size_t kHeightEntries = 4;
  // Every frame's joints at `body`'s box heights (connect_clearance.h),
  // built on first use for its table (the one frame_positions returned
  // last) and height range; the same prop placed again reuses them.
  std::shared_ptr<const JointsAtHeights> joints_at_heights(const JointClearance& body);
  // Reach classes kept (one per tile and height range; ~3 MB each for the
  // Bandai walk tile): the least recently used is dropped beyond this.
  static constexpr size_t kReachEntries = 4;
  // The reach classes of `ix`'s records for `heights` (both from this
  // cache), made on first use, its bins classed as placements need them
  // (ReachClasses::prepare); an entry is dropped with its index or heights.
  std::shared_ptr<ReachClasses> reach_classes(const std::shared_ptr<const TileIndex>& ix,
                                                const std::shared_ptr<const JointsAtHeights>& heights);
  // Forget everything (after editing a tile or motion in place).
  void clear();
  // Memory held by the cached tile indexes and frame table [bytes].
  size_t bytes() const;
  size_t tile_count() const { return tiles_.size(); }

 private:
  struct TileKey {
    const void* patch;
    const void* samples;
    const void* connections;
    size_t sample_count, connection_count;
    std::uint64_t hash;
    bool operator==(const TileKey& o) const;
  };
  struct MotionKey {
    const void* rotations = nullptr;
    const void* roots = nullptr;
    size_t rotation_count = 0, root_count = 0;
    std::uint64_t hash = 0;
    bool operator==(const MotionKey& o) const;
  };
  static TileKey key_of(const Patch& tile);
  static MotionKey key_of(const LibraryMotion& motion);
  std::vector<std::pair<TileKey, std::shared_ptr<const TileIndex>>> tiles_;  // most recent first
  MotionKey motion_key_;
  std::shared_ptr<const FramePositions> motion_;
  std::vector<std::shared_ptr<const JointsAtHeights>> heights_;  // of motion_'s table, most recent first
  struct ReachEntry {
    // Not owned (classes must not keep a dropped index alive): an entry
    // whose index or heights are gone is dropped, so an address reused by
    // a new one is never mistaken for it.
    std::weak_ptr<const TileIndex> ix;
    std::weak_ptr<const JointsAtHeights> heights;
    std::shared_ptr<ReachClasses> classes;
  };
  std::vector<ReachEntry> reach_;  // most recent first
};

}  // namespace mp::props
