#pragma once
// How far each record of a tile index (connect_index.h) can reach, as a
// small class, for the blocked pass's joint tests (connect_blocked.cpp): the
// class bounds its frame's joints at a prop's heights
// (JointsAtHeights::search_reach) in steps of kStep. A bin is read as one
// byte per record, and only the records whose class can reach the solid
// from the bin are looked at (in the index's order, which the memory reads
// ahead of), every other one being a record its own reach test would skip;
// a bin none of whose classes can reach it is not read at all. It depends
// on the tile and the height range only, so a ConnectCache keeps it for the
// next placement (connect_cache.h). A bin is classed the first time a
// placement needs it (prepare, on the calling thread before the joint
// pass's tasks read it): one more read of its records, once.
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "props/connect_clearance.h"
#include "props/connect_index.h"

namespace mp::props {

class ReachClasses {
 public:
  static constexpr double kStep = 0.01;   // class width [m]
  static constexpr int kUnbounded = 255;  // class of a record with no bound (frame outside the motion, or far reach)
  // For the index `ix` and `heights` (both kept alive by the caller while this is used).
  ReachClasses(const TileIndex& ix, const JointsAtHeights& heights);
  // Classes `bin` (one of the index's) unless it already is. Not thread-safe.
  void prepare(const TileIndex::Bin& bin);
  bool prepared(const TileIndex::Bin& bin) const { return top_[static_cast<size_t>(bin.index)] >= 0; }
  // A prepared bin's classes, one per record in the index's order, and the largest.
  const std::uint8_t* of(const TileIndex::Bin& bin) const { return class_.data() + bin.first; }
  int top(const TileIndex::Bin& bin) const { return top_[static_cast<size_t>(bin.index)]; }
  // No record of class c reaches farther than this [m] (a bound: at least
  // its search_reach, rounding included).
  static double bound(int c) { return c >= kUnbounded ? std::numeric_limits<double>::infinity() : c * kStep; }
  // The class of a reach r [m]: the smallest c with bound(c) >= r.
  static int class_of(double r);
  // The smallest class c with bound(c) + grown >= nearest: a record of a
  // lower class cannot reach `nearest` (it fails `nearest > reach + grown`
  // for its own reach, as the pass computes it) [m].
  static int first_reaching(double nearest, double grown);
  size_t bytes() const { return class_.size() + class_of_frame_.size() + top_.size() * 2; }

 private:
  std::vector<std::uint8_t> class_of_frame_;  // per LibraryMotion frame (records play few frames, many times)
  std::vector<std::uint8_t> class_;           // per record, in the index's order
  std::vector<std::int16_t> top_;             // per bin: its largest class; -1 not prepared
};

}  // namespace mp::props
