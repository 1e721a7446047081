#include "tiles/connection_search.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <memory>

#include "common/error.h"
#include "common/parallel.h"
#include "tiles/parallel_chunks.h"
#include "tiles/tile_geometry.h"

namespace mp {

namespace {

// Exits binned by perimeter coordinate (tile_geometry.h) and heading, so a
// query touches only exits near the crossing point that also face about the
// same way. Exits are numbered by their place in the bins ("slots": the
// exits of one bin are consecutive), so a bit set over slots can skip whole
// runs of dissimilar exits (FrameExitBits).
class ExitIndex {
 public:
  ExitIndex(const std::vector<PortalSeed>& exits, double size, double bin_width, double heading_width)
      : perimeter_(4 * size) {
    bins_ = std::max(1, static_cast<int>(std::ceil(perimeter_ / bin_width)));
    width_ = perimeter_ / bins_;
    headings_ = std::max(1, static_cast<int>(std::floor(2 * M_PI / heading_width)));
    heading_width_ = 2 * M_PI / headings_;
    start_.assign(static_cast<size_t>(bins_) * headings_ + 1, 0);
    std::vector<int> bin_of(exits.size());
    for (size_t i = 0; i < exits.size(); ++i) {
      const int pb = std::clamp(static_cast<int>(perimeter_coordinate(exits[i].x, exits[i].y, size) / width_), 0, bins_ - 1);
      bin_of[i] = pb * headings_ + heading_bin(exits[i].heading);
      ++start_[static_cast<size_t>(bin_of[i]) + 1];
    }
    for (size_t b = 0; b + 1 < start_.size(); ++b) start_[b + 1] += start_[b];
    items_.resize(exits.size());
    slot_of_.resize(exits.size());
    seeds_.resize(exits.size());
    std::vector<int> fill(start_.begin(), start_.end() - 1);
    for (size_t i = 0; i < exits.size(); ++i) {
      slot_of_[i] = fill[bin_of[i]]++;
      items_[slot_of_[i]] = static_cast<int>(i);
      seeds_[slot_of_[i]] = {exits[i].x, exits[i].y, exits[i].heading};
    }
    make_bin_boxes();
  }

  // An exit's position and heading, stored in slot order so the exits of a
  // bin are read contiguously.
  struct Seed {
    double x, y, heading;
  };

  int slot_of(int exit) const { return slot_of_[exit]; }
  int exit_at(int slot) const { return items_[slot]; }
  const Seed& seed(int slot) const { return seeds_[slot]; }
  int size() const { return static_cast<int>(items_.size()); }
  int bins() const { return bins_; }
  // Slots [first, end) of perimeter bin b (all its heading cells).
  int bin_first_slot(int b) const { return start_[static_cast<size_t>(b) * headings_]; }
  int bin_end_slot(int b) const { return start_[static_cast<size_t>(b + 1) * headings_]; }

  // Calls visit(slot) for the slots of the exits whose perimeter coordinate
  // lies within `radius` of `s`, whose heading lies within `yaw_radius` of
  // `yaw` (whole bins, so a few more) and whose slot bit is set in
  // `bin_bits(b)` (bin b's bits, bit 0 = the bin's first slot), in bin order
  // and, within a bin, in heading-cell order from the lowest heading asked
  // for (slot order within a cell). The heading cells asked for are one or
  // (wrapping past pi) two runs of consecutive slots in each bin, read a
  // word at a time; the caller refuses the exits out of reach (no bounding
  // boxes: the caller counts every exit visited, so the bits are loaded
  // anyway). Visiting in place, not listing the slots first, saves a store
  // and a load per slot (about 5 slots per call, 10 M calls per build).
  //
  // `tested` counts the exits of those cells with their bit set; the exits of
  // bins whose bounding box is farther than `reach` from (qx, qy) are
  // counted but not visited (the caller would refuse them: see box_beyond).
  template <class Bits, class Visit>
  void near_slots(double s, double radius, double yaw, double yaw_radius, double qx, double qy, double reach,
                  Bits&& bin_bits, std::int64_t& tested, Visit&& visit) const {
    const int lo = static_cast<int>(std::floor((s - radius) / width_));
    const int hi = static_cast<int>(std::floor((s + radius) / width_));
    const int count = std::min(hi - lo + 1, bins_);
    const double a = yaw - yaw_radius + M_PI;
    const int hlo = static_cast<int>(std::floor(a / heading_width_));
    const int hhi = static_cast<int>(std::floor((yaw + yaw_radius + M_PI) / heading_width_));
    const int hcount = std::min(hhi - hlo + 1, headings_);
    const int h0 = wrap_index(hlo, headings_);
    const int wrapped = std::max(0, h0 + hcount - headings_);  // cells 0 .. wrapped - 1 come after the others
    for (int i = 0, b = wrap_index(lo, bins_); i < count; ++i, b = b + 1 == bins_ ? 0 : b + 1) {
      const size_t cell0 = static_cast<size_t>(b) * headings_;
      const int first = start_[cell0];
      const int begin = start_[cell0 + h0], end = start_[cell0 + h0 + hcount - wrapped];
      const int wrap_end = start_[cell0 + wrapped];
      if (begin == end && first == wrap_end) continue;
      const auto bits = bin_bits(b);
      bits.prefetch_later(static_cast<int>(static_cast<unsigned>(begin - first) / 64));
      if (box_beyond(boxes_[b], qx, qy, reach)) {
        tested += count_set_bits(bits, begin - first, end - first) + count_set_bits(bits, 0, wrap_end - first);
        continue;
      }
      tested += for_each_set_bit(bits, begin - first, end - first, [&](int local) { visit(first + local); }) +
                for_each_set_bit(bits, 0, wrap_end - first, [&](int local) { visit(first + local); });
    }
  }

 private:
  struct Box {
    double min_x, max_x, min_y, max_y;
  };

  // i mod n in [0, n) (the division only when i is out of range: rarely).
  static int wrap_index(int i, int n) { return i >= 0 && i < n ? i : (i % n + n) % n; }

  // Per perimeter bin, the bounding box of its exits (all heading cells).
  void make_bin_boxes() {
    boxes_.assign(static_cast<size_t>(bins_), {0, 0, 0, 0});
    for (int b = 0; b < bins_; ++b) {
      const int first = bin_first_slot(b), end = bin_end_slot(b);
      if (first == end) continue;
      Box box{seeds_[first].x, seeds_[first].x, seeds_[first].y, seeds_[first].y};
      for (int k = first; k < end; ++k) {
        box.min_x = std::min(box.min_x, seeds_[k].x);
        box.max_x = std::max(box.max_x, seeds_[k].x);
        box.min_y = std::min(box.min_y, seeds_[k].y);
        box.max_y = std::max(box.max_y, seeds_[k].y);
      }
      boxes_[b] = box;
    }
  }

  // True when every exit of the box fails test_exits' position test
  // (dx * dx + dy * dy > reach * reach, dx = x - qx): rounding is monotonic,
  // so |dx| >= the box gap in x as computed here, and so on, exactly.
  static bool box_beyond(const Box& b, double qx, double qy, double reach) {
    const double gx = std::max({b.min_x - qx, qx - b.max_x, 0.0});
    const double gy = std::max({b.min_y - qy, qy - b.max_y, 0.0});
    return gx * gx + gy * gy > reach * reach;
  }

  // The bit ranges below are [begin, end) of a row, 0 <= begin: unsigned
  // arithmetic (shifts, not signed divisions), the words of an empty range
  // not read, and the first and last word's masks made once (most ranges
  // lie in one word).
  template <class Bits>
  static std::int64_t count_set_bits(const Bits& bits, int begin, int end) {
    if (begin >= end) return 0;
    const unsigned first = static_cast<unsigned>(begin) / 64, last = static_cast<unsigned>(end - 1) / 64;
    const std::uint64_t head = ~std::uint64_t{0} << (static_cast<unsigned>(begin) % 64);
    const std::uint64_t tail = ~std::uint64_t{0} >> (63 - static_cast<unsigned>(end - 1) % 64);
    if (first == last) return popcount64(bits[static_cast<int>(first)] & head & tail);
    std::int64_t n = popcount64(bits[static_cast<int>(first)] & head);
    for (unsigned w = first + 1; w < last; ++w) n += popcount64(bits[static_cast<int>(w)]);
    return n + popcount64(bits[static_cast<int>(last)] & tail);
  }

  // Set bits of a word, without the C library call __builtin_popcountll
  // becomes on baseline x86-64 (no POPCNT instruction): the usual SWAR sum.
  static int popcount64(std::uint64_t x) {
    x -= (x >> 1) & 0x5555555555555555ull;
    x = (x & 0x3333333333333333ull) + ((x >> 2) & 0x3333333333333333ull);
    x = (x + (x >> 4)) & 0x0f0f0f0f0f0f0f0full;
    return static_cast<int>((x * 0x0101010101010101ull) >> 56);
  }

  // f(i) for the set bits i of `bits` in [begin, end), ascending, a word at
  // a time; returns how many.
  template <class Bits, class F>
  static std::int64_t for_each_set_bit(const Bits& bits, int begin, int end, F&& f) {
    if (begin >= end) return 0;
    const unsigned first = static_cast<unsigned>(begin) / 64, last = static_cast<unsigned>(end - 1) / 64;
    const std::uint64_t tail = ~std::uint64_t{0} >> (63 - static_cast<unsigned>(end - 1) % 64);
    std::uint64_t word = bits[static_cast<int>(first)] & (~std::uint64_t{0} << (static_cast<unsigned>(begin) % 64));
    std::int64_t n = 0;
    for (unsigned w = first;; word = bits[static_cast<int>(++w)]) {
      if (w == last) word &= tail;
      for (; word; word &= word - 1, ++n) f(static_cast<int>(w * 64) + __builtin_ctzll(word));
      if (w == last) return n;
    }
  }
  int heading_bin(double yaw) const {
    const double a = wrap_angle(yaw) + M_PI;  // [0, 2 pi]
    return std::clamp(static_cast<int>(a / heading_width_), 0, headings_ - 1);
  }
  double perimeter_, width_ = 1, heading_width_ = 1;
  int bins_ = 1, headings_ = 1;
  std::vector<int> start_, items_, slot_of_;
  std::vector<Seed> seeds_;
  std::vector<Box> boxes_;  // per perimeter bin
};

// "Frame k is similar to exit x's frame", per perimeter bin one row of bits
// per database frame over the bin's slots (ExitIndex): the search tests every
// exit near the path at the frame it reaches the boundary, so the bins' rows
// of that frame are read contiguously and dissimilar exits are skipped a word
// at a time. (Measured on the 93-take Bandai tile: 1.26e9 position/heading
// tests before, one per exit in the bins; about 6 % of the pairs are
// similar.) The bits (frames x exits) outgrow the cache, so a bin's rows of
// consecutive frames lie together: walks play consecutive frames. Measured
// there (perf, 1 thread): 20 % of the search stalled on these loads in the
// frame-major layout, 14.5 % bin-major.
class FrameExitBits {
 public:
  FrameExitBits(const std::vector<PortalSeed>& exits, const ExitIndex& index, const SimilarityIndex& similar,
                int frames, int threads)
      : frames_(static_cast<size_t>(frames)) {
    // Bin-major, and within a bin word-major: word w of bin b's rows of
    // every frame together, so a walk that stays near one stretch of the
    // boundary reads consecutive memory, and only the words of the heading
    // cells it asks for (8 frames' per cache line however many exits a bin
    // holds).
    size_t base = 0;
    for (int b = 0; b < index.bins(); ++b) {
      const size_t words = (static_cast<size_t>(index.bin_end_slot(b) - index.bin_first_slot(b)) + 63) / 64;
      bins_.push_back({base, words});
      base += frames_ * words;
    }
    bins_.push_back({base, 0});  // the end of the last bin
    // Bins are disjoint stretches of the bits: each thread clears and sets
    // its own bins' (first touch of the memory on that thread; OR is
    // order-free, so the bits are the same on any number of threads).
    bits_.reset(new std::uint64_t[std::max<size_t>(base, 1)]);
    const int chunks = base < (size_t{1} << 20) ? 1 : tile_threads(threads);
    parallel_chunks(static_cast<size_t>(index.bins()), chunks, [&](int, size_t b0, size_t b1) {
      std::fill(bits_.get() + bins_[b0].base, bits_.get() + bins_[b1].base, std::uint64_t{0});
      for (size_t b = b0; b < b1; ++b) set_bin_bits(exits, index, similar, static_cast<int>(b));
    });
  }
  // One frame's bits of one bin: row[w] = word w (bit 0 of word 0 = the
  // bin's first slot).
  class Row {
   public:
    Row(const std::uint64_t* first, size_t stride, size_t later) : first_(first), stride_(stride), later_(later) {}
    std::uint64_t operator[](int w) const { return first_[static_cast<size_t>(w) * stride_]; }
    // Asks the cache for word w of the frames a cache line later: a walk
    // near the boundary reads them a few frames later.
    void prefetch_later(int w) const { __builtin_prefetch(first_ + static_cast<size_t>(w) * stride_ + later_); }

   private:
    const std::uint64_t* first_;
    size_t stride_, later_;  // frames per word; frames to the one prefetched (within the take of frames)
  };
  Row bin_row(int b, int frame) const {
    const size_t f = static_cast<size_t>(frame);
    return {bits_.get() + bins_[b].base + f, frames_, std::min<size_t>(8, frames_ - 1 - f)};
  }

 private:
  struct Bin {
    size_t base, words;
  };
  // Bit (frame, exit) for each exit of bin b and each frame similar to its own.
  void set_bin_bits(const std::vector<PortalSeed>& exits, const ExitIndex& index, const SimilarityIndex& similar,
                    int b) {
    const int first = index.bin_first_slot(b);
    for (int slot = first; slot < index.bin_end_slot(b); ++slot) {
      const int local = slot - first;
      const std::uint64_t bit = std::uint64_t{1} << (local % 64);
      const int f = exits[static_cast<size_t>(index.exit_at(slot))].frame;
      word(b, f, local) |= bit;
      const std::int32_t* nb = similar.neighbours_of(f);
      for (int k = 0; k < similar.neighbour_count(f); ++k) word(b, nb[k], local) |= bit;
    }
  }
  std::uint64_t& word(int b, int frame, int local) {
    return bits_[bins_[b].base + static_cast<size_t>(local / 64) * frames_ + static_cast<size_t>(frame)];
  }
  size_t frames_;
  std::vector<Bin> bins_;
  std::unique_ptr<std::uint64_t[]> bits_;
};

// The neighbours of f that are local minima of the distance along their
// take (a run of consecutive similar frames keeps only its closest frame, as
// motion graphs keep transitions at local minima), nearest first when
// `by_distance`, else in frame order.
void local_minima(const SimilarityIndex& similar, int f, bool by_distance, std::vector<int>& out) {
  out.clear();
  const int n = similar.neighbour_count(f);
  const std::int32_t* nb = similar.neighbours_of(f);
  const float* d = similar.distances_of(f);
  for (int i = 0; i < n; ++i) {
    const bool left = i > 0 && nb[i - 1] == nb[i] - 1 && d[i - 1] < d[i];
    const bool right = i + 1 < n && nb[i + 1] == nb[i] + 1 && d[i + 1] <= d[i];
    if (!left && !right) out.push_back(i);
  }
  if (by_distance)
    std::stable_sort(out.begin(), out.end(), [&](int a, int b) { return d[a] < d[b]; });
  for (int& i : out) i = nb[i];
}

// Jump targets of the frames near take ends (the only frames that jump),
// computed once: local minima, nearest first, at most `fanout`, each with a
// frame after it to play, none a stutter within the same take.
class JumpTable {
 public:
  JumpTable(const SimilarityIndex& similar, const std::vector<int>& take_end, const TileParams& p) {
    const int frames = static_cast<int>(take_end.size());
    slot_.assign(static_cast<size_t>(frames), -1);
    if (p.max_jumps == 0) return;
    std::vector<int> candidates;
    for (int k = 0; k < frames; ++k) {
      if (take_end[k] - k > p.jump_window) continue;
      if (p.local_minima_only) {
        local_minima(similar, k, true, candidates);
      } else {
        candidates.assign(similar.neighbours_of(k), similar.neighbours_of(k) + similar.neighbour_count(k));
      }
      std::vector<int> kept;
      for (const int j : candidates) {
        if (static_cast<int>(kept.size()) >= p.jump_fanout) break;
        if (j + 1 >= take_end[j]) continue;
        if (take_end[j] == take_end[k] && std::abs(j - k) < 10) continue;  // a stutter, not a transition
        kept.push_back(j);
      }
      slot_[k] = static_cast<int>(lists_.size());
      lists_.push_back(std::move(kept));
    }
  }
  const std::vector<int>& targets(int k) const { return slot_[k] < 0 ? empty_ : lists_[slot_[k]]; }

 private:
  std::vector<int> slot_;
  std::vector<std::vector<int>> lists_;
  std::vector<int> empty_;
};

class Walker {
 public:
  Walker(const GroundPath& path, const SimilarityIndex& similar, const PortalSet& portals, const TileParams& p,
         const ExitIndex& index, const FrameExitBits& exit_similar, const JumpTable& jumps,
         const std::vector<int>& take_end)
      : path_(path), similar_(similar), portals_(portals), p_(p), index_(index), exit_similar_(exit_similar),
        jumps_(jumps), take_end_(take_end),
        best_(portals.exits.size(), -1), best_cost_(portals.exits.size(), kNone),
        per_position_(1 / std::max(p.max_position_edit, 1e-9)), per_heading_(1 / std::max(p.max_heading_edit, 1e-9)) {
    per_position2_ = per_position_ * per_position_;
    max_frames_ = std::max(1, static_cast<int>(std::lround(p.max_duration * p.fps)));
    grow_played(std::min(max_frames_, 256));
  }

  // All connections of entry e (cheapest per exit), appended to `out`.
  void search_entry(int e, std::vector<FoundConnection>& out) {
    entry_ = e;
    found_.clear();
    const PortalSeed& en = portals_.entries[e];
    starts_.clear();
    starts_.push_back(en.frame);
    if (p_.local_minima_only) {
      local_minima(similar_, en.frame, true, scratch_);
      starts_.insert(starts_.end(), scratch_.begin(), scratch_.end());
    } else {
      const int n = similar_.neighbour_count(en.frame);
      const std::int32_t* nb = similar_.neighbours_of(en.frame);
      starts_.insert(starts_.end(), nb, nb + n);
    }
    if (p_.max_starts > 0 && static_cast<int>(starts_.size()) > p_.max_starts) starts_.resize(p_.max_starts);
    for (int a : starts_) {
      if (a + 1 >= take_end_[a]) continue;  // nothing to play after it
      ++stats.start_frames;
      const double theta = en.heading - path_.yaw[a];
      const double c = std::cos(theta), s = std::sin(theta);
      const double tx = en.x - (c * path_.x[a] - s * path_.y[a]);
      const double ty = en.y - (s * path_.x[a] + c * path_.y[a]);
      walk(a, theta, tx, ty, 0.0, 0);
    }
    for (const auto& f : found_) {
      best_[index_.slot_of(f.exit)] = -1;
      best_cost_[index_.slot_of(f.exit)] = kNone;
    }
    for (auto& f : found_) out.push_back(std::move(f));
  }

  SearchStats stats;

 private:
  void walk(int start, double theta, double tx, double ty, double s, int jumps) {
    const int mark = played_;
    runs_.push_back({start, 0, theta, tx, ty});
    const double c = std::cos(theta), sn = std::sin(theta);
    const int end = take_end_[start];
    // Locals the compiler need not reload after each store of a played
    // frame (a double store may alias the parameters as far as it knows);
    // the played frames fill arrays grown by doubling (up to max_frames_,
    // which max_duration does not bound), so a step stores after one
    // compare instead of three push_backs.
    const double size = p_.size, max_reach = p_.max_position_edit, reach_per_metre = p_.position_edit_per_metre;
    const double min_length = p_.min_length;
    const bool may_jump = jumps < p_.max_jumps;
    const int jump_window = p_.jump_window, max_frames = max_frames_;
    const double* px = path_.x.data();
    const double* py = path_.y.data();
    double* xs = xs_.data();
    double* ys = ys_.data();
    double* ss = ss_.data();
    int n = played_;
    bool played = n > 0;
    double last_x = played ? xs[n - 1] : 0, last_y = played ? ys[n - 1] : 0;
    std::int64_t steps = 0;
    for (int k = start; k < end; ++k) {
      ++steps;
      const double qx = c * px[k] - sn * py[k] + tx;
      const double qy = sn * px[k] + c * py[k] + ty;
      if (played) {
        const double ex = qx - last_x, ey = qy - last_y;
        s += std::sqrt(ex * ex + ey * ey);
      }
      const double reach = std::min(max_reach, reach_per_metre * s);
      const double out = outside_distance(qx, qy, size);  // boundary_distance, sharing the sqrt
      const double to_boundary = out > 0 ? out : std::min({qx, size - qx, qy, size - qy});
      if (played && s >= min_length && to_boundary <= reach) {
        played_ = n;  // the frames edited_path_inside reads
        test_exits(k, qx, qy, theta, s, reach);
      }
      if (out > reach + 1e-9) break;
      if (n >= max_frames) break;
      if (n == played_capacity_) {
        grow_played(std::min(max_frames, 2 * n));
        xs = xs_.data(), ys = ys_.data(), ss = ss_.data();
      }
      xs[n] = qx;
      ys[n] = qy;
      ss[n] = s;
      ++n;
      played = true;
      last_x = qx;
      last_y = qy;
      ++runs_.back().count;
      if (may_jump && end - k <= jump_window) {
        played_ = n;
        const std::vector<int>& targets = jumps_.targets(k);
        for (const int j : targets) {
          const double t2 = theta + path_.yaw[k] - path_.yaw[j];
          const double c2 = std::cos(t2), s2 = std::sin(t2);
          // Frame j placed where frame k is; play on from j + 1.
          walk(j + 1, t2, qx - (c2 * px[j] - s2 * py[j]), qy - (s2 * px[j] + c2 * py[j]), s, jumps + 1);
        }
        xs = xs_.data(), ys = ys_.data(), ss = ss_.data();  // the jumped walks may have grown them
      }
    }
    stats.steps += steps;
    runs_.pop_back();
    played_ = mark;
  }

  void grow_played(int capacity) {
    played_capacity_ = capacity;
    xs_.resize(static_cast<size_t>(capacity));
    ys_.resize(static_cast<size_t>(capacity));
    ss_.resize(static_cast<size_t>(capacity));
  }

  // Frame k reaches the boundary near (qx, qy): try the exits around it.
  void test_exits(int k, double qx, double qy, double theta, double s, double reach) {
    const double yaw_reach = std::min(p_.max_heading_edit, p_.heading_edit_per_metre * s);
    const double yaw = wrap_angle(path_.yaw[k] + theta);
    const double jump_cost = 0.5 * static_cast<double>(runs_.size() - 1);
    const double reach2 = reach * reach;
    const auto visit = [&](int slot) {
      const ExitIndex::Seed& x = index_.seed(slot);
      const double dx = x.x - qx, dy = x.y - qy;
      const double d2 = dx * dx + dy * dy;
      double dyaw = x.heading - yaw;  // both in (-pi, pi]
      dyaw = dyaw > M_PI ? dyaw - 2 * M_PI : dyaw;
      dyaw = dyaw <= -M_PI ? dyaw + 2 * M_PI : dyaw;
      // Within reach and, as a lower bound of its cost, cheaper than the run
      // kept for the exit (kNone when none is: a kept run at most as costly
      // wins anyway, so hypot and the divisions are skipped). All three
      // tests at once, one rarely taken branch: about 2 % of the visited
      // exits pass, and three branches mispredicted often.
      const bool near = (d2 <= reach2) & (std::abs(dyaw) <= yaw_reach);
      if (near & may_be_cheaper(best_cost_[slot], d2, dyaw, jump_cost)) offer(slot, k, s, dx, dy, dyaw);
    };
    index_.near_slots(perimeter_coordinate(qx, qy, p_.size), 1.5 * reach + 1e-9, yaw, yaw_reach, qx, qy, reach,
                      [&](int b) { return exit_similar_.bin_row(b, k); }, stats.exit_tests, visit);
  }

  // The run so far ends at frame k, (dx, dy, dyaw) from the exit in `slot`:
  // kept when cheaper than that exit's kept run and its edited path stays
  // inside the tile.
  void offer(int slot, int k, double s, double dx, double dy, double dyaw) {
    const double cost = edit_cost(std::hypot(dx, dy), dyaw);
    if (best_cost_[slot] <= cost) return;
    if (!edited_path_inside(dx, dy, s)) return;
    const int prev = best_[slot];
    best_cost_[slot] = cost;
    ++stats.candidates;
    FoundConnection f;
    f.entry = entry_;
    f.exit = index_.exit_at(slot);
    f.runs = runs_;
    f.end_frame = k;
    f.length = s;
    f.dx = dx;
    f.dy = dy;
    f.dyaw = dyaw;
    f.cost = cost;
    if (prev >= 0) {
      found_[prev] = std::move(f);
    } else {
      best_[slot] = static_cast<int>(found_.size());
      found_.push_back(std::move(f));
    }
  }

  // The cost of a run ending `distance` and `dyaw` from an exit: the edit
  // relative to the tolerances, + 0.5 per jump.
  double edit_cost(double distance, double dyaw) const {
    return distance / std::max(p_.max_position_edit, 1e-9) + std::abs(dyaw) / std::max(p_.max_heading_edit, 1e-9) +
           0.5 * static_cast<double>(runs_.size() - 1);
  }

  // False only when edit_cost(hypot(dx, dy), dyaw) >= `kept` for d2 = dx *
  // dx + dy * dy, so offer (which compares the exact cost) would refuse the
  // run anyway: the position term against what `kept` leaves of the
  // others, compared squared, so no square root (its latency was most of a
  // visit). Reciprocals for the divisions and the squares are each within a
  // few units in the last place of their exact counterparts; `kept` is
  // raised by far more than their error (a true run is never refused, a
  // few hopeless ones reach offer). kNone leaves an infinite room: true.
  bool may_be_cheaper(double kept, double d2, double dyaw, double jump_cost) const {
    const double room = kept * (1 + 1e-9) - (std::abs(dyaw) * per_heading_ + jump_cost);
    return (room > 0) & (d2 * per_position2_ < room * room);
  }

  bool edited_path_inside(double dx, double dy, double s) const {
    const double lo = -p_.inside_tolerance, hi = p_.size + p_.inside_tolerance;
    for (int i = 1; i < played_; ++i) {
      const double u = s > 0 ? ss_[i] / s : 0.0;
      const double x = xs_[i] + dx * u, y = ys_[i] + dy * u;
      if (x < lo || x > hi || y < lo || y > hi) return false;
    }
    return true;
  }

  const GroundPath& path_;
  const SimilarityIndex& similar_;
  const PortalSet& portals_;
  const TileParams& p_;
  const ExitIndex& index_;
  const FrameExitBits& exit_similar_;
  const JumpTable& jumps_;
  const std::vector<int>& take_end_;
  static constexpr double kNone = std::numeric_limits<double>::infinity();
  std::vector<int> best_;          // exit slot -> index in found_, -1
  std::vector<double> best_cost_;  // exit slot -> cost of found_[best_[slot]], kNone
  double per_position_, per_heading_;  // 1 / the edit tolerances (may_be_cheaper)
  double per_position2_ = 0;           // per_position_ squared
  std::vector<FoundConnection> found_;
  std::vector<PlacedRun> runs_;
  std::vector<double> xs_, ys_, ss_;  // played frames: placed position, arc length (max_frames_ each)
  int played_ = 0;                    // frames played so far (of the run being walked)
  int played_capacity_ = 0;           // the arrays' size
  std::vector<int> starts_, scratch_;
  int entry_ = -1, max_frames_ = 1;
};

}  // namespace

std::vector<int> similarity_rows_read(const Database& db, const PortalSet& portals, const TileParams& params) {
  std::vector<std::uint8_t> read(static_cast<size_t>(db.frame_count()), 0);
  for (const PortalSeed& x : portals.entries) read[static_cast<size_t>(x.frame)] = 1;  // starts (Walker)
  for (const PortalSeed& x : portals.exits) read[static_cast<size_t>(x.frame)] = 1;    // FrameExitBits
  if (params.max_jumps > 0) {  // JumpTable
    for (const Take& t : db.takes) {
      const int end = t.first_frame + t.frame_count;
      for (int f = std::max(t.first_frame, end - params.jump_window); f < end; ++f) read[static_cast<size_t>(f)] = 1;
    }
  }
  std::vector<int> rows;
  for (int f = 0; f < db.frame_count(); ++f)
    if (read[static_cast<size_t>(f)]) rows.push_back(f);
  return rows;
}

std::vector<FoundConnection> search_connections(const GroundPath& path, const Database& db,
                                                const SimilarityIndex& similar, const PortalSet& portals,
                                                int entry_limit, const TileParams& params, SearchStats* stats,
                                                Progress* progress) {
  require(similar.frame_count() == db.frame_count(), "connection search: similarity index has " +
                                                         std::to_string(similar.frame_count()) +
                                                         " frames, the database " +
                                                         std::to_string(db.frame_count()));
  for (int f : similarity_rows_read(db, portals, params))
    require(similar.row_listed(f), "connection search: the similarity index has no list for frame " +
                                       std::to_string(f) + "; compute it for similarity_rows_read(...) or all rows");
  std::vector<int> take_end(static_cast<size_t>(db.frame_count()));
  for (const Take& t : db.takes)
    for (int f = t.first_frame; f < t.first_frame + t.frame_count; ++f) take_end[f] = t.first_frame + t.frame_count;
  const ExitIndex index(portals.exits, params.size, std::max(0.05, params.max_position_edit),
                        std::max(0.05, params.max_heading_edit));
  const FrameExitBits exit_similar(portals.exits, index, similar, db.frame_count(), params.threads);
  const JumpTable jumps(similar, take_end, params);

  std::vector<std::vector<FoundConnection>> per_entry(static_cast<size_t>(entry_limit));
  ThreadPool pool(std::min(thread_count(params.threads), std::max(1, entry_limit)));
  // One Walker per worker (its buffers are reused over the entries it takes).
  std::vector<std::unique_ptr<Walker>> walkers(static_cast<size_t>(pool.threads()));
  std::atomic<bool> stop{false};
  pool.run(entry_limit, [&](int e, int worker) {
    if (stop) return;
    std::unique_ptr<Walker>& w = walkers[static_cast<size_t>(worker)];
    if (!w) w = std::make_unique<Walker>(path, similar, portals, params, index, exit_similar, jumps, take_end);
    w->search_entry(e, per_entry[static_cast<size_t>(e)]);
    if (worker == 0 && (e & 15) == 0) {  // progress is only called on the calling thread
      report_progress(progress, "connections", std::min(1.0, static_cast<double>(e) / std::max(1, entry_limit)));
      if (progress && progress->cancelled()) stop = true;
    }
  });
  check_cancelled(progress);
  size_t total = 0;
  for (const auto& list : per_entry) total += list.size();
  std::vector<FoundConnection> all;
  all.reserve(total);
  for (auto& list : per_entry) {
    for (auto& c : list) all.push_back(std::move(c));
    std::vector<FoundConnection>().swap(list);
  }
  if (stats) {
    *stats = {};
    for (const auto& w : walkers) {
      if (!w) continue;
      stats->start_frames += w->stats.start_frames;
      stats->steps += w->stats.steps;
      stats->exit_tests += w->stats.exit_tests;
      stats->candidates += w->stats.candidates;
    }
  }
  return all;
}

void add_symmetric_connections(std::vector<FoundConnection>& connections, int base_count, double size, int threads) {
  const size_t n = connections.size();
  for (const FoundConnection& f : connections)
    require(f.entry < base_count, "symmetric connections: entry is already a copy");
  // Copy r of connection i goes to r * n + i, as the push_back loop of
  // r = 1..3 over i put it; each copy reads only its base connection.
  connections.resize(4 * n);
  parallel_chunks(3 * n, std::min<int>(tile_threads(threads), 3), [&](int, size_t begin, size_t end) {
    for (size_t j = begin; j < end; ++j)
      connections[n + j] = symmetric_copy(connections[j % n], 1 + static_cast<int>(j / n), base_count, size);
  });
}

FoundConnection symmetric_copy(const FoundConnection& base, int r, int base_count, double size) {
  const double c0 = size / 2;
  const double a = r * M_PI / 2, c = std::cos(a), s = std::sin(a);
  FoundConnection f = base;
  f.entry = symmetric_entry(f.entry, r, base_count);
  f.exit = symmetric_exit(f.exit, r, base_count);
  for (PlacedRun& run : f.runs) {
    run.theta += a;
    const double x = run.tx - c0, y = run.ty - c0;
    run.tx = c * x - s * y + c0;
    run.ty = s * x + c * y + c0;
  }
  const double dx = f.dx, dy = f.dy;
  f.dx = c * dx - s * dy;
  f.dy = s * dx + c * dy;
  return f;
}

SampleRecipe connection_recipe(const FoundConnection& c, std::vector<SampleRun>& runs) {
  SampleRecipe recipe;
  recipe.first_run = static_cast<std::int32_t>(runs.size());
  recipe.run_count = static_cast<std::int32_t>(c.runs.size());
  for (const PlacedRun& run : c.runs)
    runs.push_back({run.first, run.count, run.theta, std::cos(run.theta), std::sin(run.theta), run.tx, run.ty});
  recipe.length = c.length;
  recipe.dx = c.dx;
  recipe.dy = c.dy;
  recipe.dyaw = c.dyaw;
  return recipe;
}

GroundView ground_view(const GroundPath& path) { return {path.x.data(), path.y.data(), path.yaw.data(), 1}; }

void connection_samples(const FoundConnection& c, const GroundPath& path, std::vector<RootSample>& out) {
  std::vector<SampleRun> runs;
  play_recipe(connection_recipe(c, runs), runs.data(), ground_view(path), out);
}

}  // namespace mp
