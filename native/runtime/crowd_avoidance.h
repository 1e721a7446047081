#pragma once
// Avoidance for a Crowd (crowd.h): where every character's committed segment
// lies (listed in the cell of its move, with its ground box) and whether a
// candidate move would come within the avoidance radius of any of them.
//
// A segment's ground points are its samples placed in the world and, past
// its end, their straight extrapolation avoid_horizon frames on: a
// character is committed to keep going through the exit, so that space is
// as good as reserved. Checks run every avoid_stride-th frame.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "runtime/moves.h"
#include "runtime/world.h"

namespace mp {

// What checks read: the cell lists [i0, i1] x [j0, j1] (grid indices),
// and of their entries only those whose boxes are not apart from `near`
// (the union of the checked moves' boxes grown by the radius [m]: min x,
// min y, max x, max y). An entry apart from it was rejected by its box.
struct CellRect {
  int i0 = std::numeric_limits<int>::max(), j0 = std::numeric_limits<int>::max(), i1 = -1, j1 = -1;
  double near[4] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
                    -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  bool empty() const { return i0 > i1 || j0 > j1; }
  void add(int a0, int b0, int a1, int b1, double x0, double y0, double x1, double y1) {
    i0 = std::min(i0, a0);
    j0 = std::min(j0, b0);
    i1 = std::max(i1, a1);
    j1 = std::max(j1, b1);
    near[0] = std::min(near[0], x0);
    near[1] = std::min(near[1], y0);
    near[2] = std::max(near[2], x1);
    near[3] = std::max(near[3], y1);
  }
  // Could a check have looked past the box test at an entry with this box?
  bool may_read(const double* box) const {
    return !(box[0] > near[2] || box[2] < near[0] || box[1] > near[3] || box[3] < near[1]);
  }
};

// A segment a character plays, from global frame `start`.
struct CrowdSegment {
  Move move;
  std::int64_t start = 0;  // global frame of its first sample
  // Samples before this one are not played: a turn inside a segment
  // (crowd_turns.cpp) plays its move from sample `skip` on, at frame start + skip.
  std::int32_t skip = 0;
};

class Avoidance {
 public:
  // radius [m, 0 = off], stride [frames, >= 1], horizon [frames, >= 0];
  // lib (may be null): its tile connections' sample boxes are tabled once.
  Avoidance(int characters, int cells, double radius, int stride, int horizon, const Library* lib = nullptr);

  // Character k now plays `s` (replacing the segment placed before, if any).
  void place(const World& w, int k, const CrowdSegment& s);
  // Would character k playing m from frame t come within the radius of
  // somebody's committed segment? With min_d, also the closest distance
  // (and every neighbour is looked at). committed_only: only while both
  // play committed samples (no extrapolation past either end). from: frames
  // before it are not looked at (a move entered part-way, t its sample 0's frame).
  // give_up (with min_d): stop looking once a neighbour within the radius is
  // at most give_up away; *min_d is then the closest found so far (<= give_up),
  // enough for a caller that only wants moves farther than give_up from all.
  bool conflicts(const World& w, int k, const Move& m, std::int64_t t, double* min_d, bool committed_only = false,
                 std::int64_t from = std::numeric_limits<std::int64_t>::min(),
                 double give_up = -std::numeric_limits<double>::infinity(), CellRect* read = nullptr) const;

  // Is somebody other than k (a segment listed in the cells under (x, y)
  // grown by reach, one ring more, or on a prop) at frame t within reach
  // [m] of (x, y), at frame t of its committed frames or their
  // extrapolation? Frame t is the first one conflicts() compares for a move
  // played from t on (from = t), and it looks at those cells for any move
  // whose box holds a point within `radius - reach` of (x, y); so then every
  // tile move standing within radius - reach of (x, y) at frame t conflicts
  // (crowd_turns.cpp: a turn's B stands within the position tolerance of A).
  bool someone_within(const World& w, int k, int cell, double x, double y, std::int64_t t, double reach) const;

  // Ground point of character k at frame t (its segment's sample, clamped to
  // the segment's frames), from the span cached when it was placed.
  void ground_at(int k, std::int64_t t, double& x, double& y) const {
    const Placed& p = chars_[static_cast<size_t>(k)];
    const std::int64_t i = std::max<std::int64_t>(0, std::min<std::int64_t>(t - p.seg.start, p.span.count - 1));
    p.span.world(p.span.samples[i], x, y);
  }
  // Characters on bridges or prop patches are looked at wherever they are
  // listed: a check's result then depends on more than its CellRect.
  bool reads_only_its_cells() const { return prop_chars_.empty(); }
  // Ground box of character k's segment, as listed in its cell.
  const double* box_of(int k) const { return chars_[static_cast<size_t>(k)].box; }
  // Cell character k's segment is listed in.
  int cell_of(int k) const { return chars_[static_cast<size_t>(k)].seg.move.cell; }
  // Is anybody's segment listed in cell c (a bridge or prop patch: the cell of its move)?
  bool anyone_in(int c) const { return !cell_chars_[static_cast<size_t>(c)].empty(); }
  // Characters on a bridge or prop patch segment, ascending.
  const std::vector<std::int32_t>& prop_characters() const { return prop_chars_; }
  // Bytes of the per-character arrays (Crowd::bytes_per_character).
  std::size_t held_bytes() const {
    std::size_t bytes = chars_.capacity() * sizeof(Placed) + prop_chars_.capacity() * sizeof(std::int32_t);
    for (const auto& list : cell_chars_) bytes += list.capacity() * sizeof(CellEntry);
    return bytes;
  }
  // Spans are cached: call after the World's tables or prop slots change.
  void refresh_spans(const World& w);

 private:
  struct Placed {
    CrowdSegment seg;
    SampleSpan span;  // w.span(seg.move), cached: avoidance and measurement read it every frame
    bool placed = false;
    // Every ground point of the segment, extrapolation included [m]: min x, min y, max x, max y.
    double box[4] = {0, 0, 0, 0};
  };
  void segment_box(const World& w, const Move& m, const SampleSpan& sp, double* box) const;
  // The cell lists conflicts() reads for a move listed in cell `home` whose
  // box grown by the radius is [x0, x1] x [y0, y1]: the cells under it and
  // home, one ring more (grid indices, clamped).
  void cells_near(const World& w, int home, double x0, double y0, double x1, double y1, int& i0, int& j0, int& i1,
                  int& j1) const;

  double radius_;
  int stride_, horizon_;
  std::vector<Placed> chars_;
  // Per cell, the characters whose segment is listed there (in the order
  // they were placed), each with its box: the checks reject most neighbours
  // by box reading the cell's list in a row rather than one Placed per
  // neighbour (a cache miss each at 100,000 characters).
  struct CellEntry {
    double box[4];
    std::int32_t k;
  };
  std::vector<std::vector<CellEntry>> cell_chars_;
  std::vector<std::int32_t> prop_chars_;
  // Per library patch (tiles only), per connection: min x, min y, max x,
  // max y of its samples in the tile frame (a tile move's box is them
  // shifted by the cell origin: the same doubles as placing every sample).
  std::vector<std::vector<float>> tile_box_;
};

}  // namespace mp
