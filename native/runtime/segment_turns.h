#pragma once
// Turning inside a segment (docs/runtime.md "Turns inside a segment"): the
// places where a character playing tile connection A may leave it for
// connection B of the same tile, mid-way, without waiting for A's exit.
//
// A turn (A, i) -> (B, j) joins sample i of A to sample j of B when, in the
// tile's frame, the two samples stand within `position_tolerance` of each
// other and head within `heading_tolerance`, and the played poses are
// within `threshold` of each other by the transition distance below. The
// crowd plays B from sample j on at the frame A would have played sample i,
// with the junction blending tile junctions get, so the only change a turn
// makes to the motion is one more blended junction.
//
// Transition distance: the frame distance of motion/frame_distance.h (the
// one the tiles' similarity search uses: its weights, units and sum; in
// weighted radians, the unit of the similarity threshold), with the
// features the runtime has. The runtime sees no build code and no capture
// takes, so they come from the library's played samples: each joint's
// rotation (the pelvis in its ground heading frame, the joints below it
// local), its rotation rate towards the next played sample of the same
// connection [rad/s], and the pelvis ground velocity in its heading frame
// [m/s] (the samples carry the ground path only, so no vertical part).
//
// Searched per turn point on first use (the samples of each floor patch a
// layout uses are bucketed once), from the library alone. Many samples of a
// tile play the same library frame (its connections share the capture), so
// a search keeps each frame's per-joint distance terms (motion/frame_distance.h)
// as it computes them and sums them again, in the same order, for every
// other sample playing that frame: the same distances to the bit. Before
// those terms, a lower bound from 16 floats per frame
// (motion/frame_distance_bound.h) drops the samples that cannot come within
// the bound the search has reached, with a margin that keeps it exact.
#include <cstdint>
#include <unordered_map>
#include <utility>
#include <vector>

#include "library/patch.h"
#include "motion/frame_distance.h"
#include "motion/frame_distance_bound.h"

namespace mp {

struct SegmentTurnParams {
  double position_tolerance = 0.05;  // [m, > 0] sample ground points this close
  double heading_tolerance = 0.1;    // [rad, > 0] headings this close
  double threshold = 0.15;           // [weighted rad, > 0] transition distance below this (the tiles' default similarity threshold)
  int stride = 4;                    // [frames, >= 1] turn points on A at every stride-th sample
  int min_tail = 8;                  // [frames, >= 1] B must still play this many samples after j (and A after i)
  double velocity_weight = kDefaultVelocityWeight;          // nu [s]
  double root_velocity_weight = kDefaultRootVelocityWeight;  // mu [rad s / m]
};

struct SegmentTurn {
  std::int32_t at = 0;        // sample index in A where the character leaves it
  std::int32_t to_conn = -1;  // connection B of the same patch
  std::int32_t to_sample = 0; // sample index in B played at that frame
  float distance = 0;         // transition distance [weighted rad]
};

// The turns at one turn point, nearest first: at most one per side of the tile.
struct SegmentTurnList {
  int count = 0;
  SegmentTurn turns[4];
  const SegmentTurn* begin() const { return turns; }
  const SegmentTurn* end() const { return turns + count; }
};

// Bit of a tile side (Side & 3) in a mask of sides a turn may leave through.
constexpr int segment_turn_side_bit(int side) { return 1 << (side & 3); }
constexpr int kAllTurnSides = 15;

class SegmentTurns {
 public:
  // Turn search over the floor patches listed (library patch indices);
  // throws mp::Error for parameters out of range. `lib` must outlive this.
  SegmentTurns(const Library& lib, const std::vector<int>& patches, const SegmentTurnParams& params);

  // Whether sample i of connection `conn` of `patch` is a turn point:
  // i = stride, 2 stride, ... with min_tail samples of A after it.
  bool is_turn_point(int patch, int conn, int i) const;
  // The turns at turn point i of that connection, nearest first: per side
  // of the tile in `sides` (segment_turn_side_bit), the nearest pose among
  // the connections leaving through it (through another exit than A's).
  // Each side is searched the first time it is asked for and kept, so a
  // crowd pays only for the turn points, and the sides of them, its
  // characters need; the nearest pose per side does not depend on the
  // other sides, so the answer does not depend on when or with which
  // sides it is asked. Empty for other points.
  SegmentTurnList at(int patch, int conn, int i, int sides = kAllTurnSides);
  // Test-only reference: the turns at that point by the search without the
  // per-frame terms (every distance computed afresh by frame_distance2, not
  // kept), all sides at once, then those in `sides`; at() must return
  // exactly these.
  SegmentTurnList at_reference(int patch, int conn, int i, int sides = kAllTurnSides);
  // Turn points searched (for at least one side).
  std::int64_t points_searched() const { return static_cast<std::int64_t>(found_.size()); }
  const SegmentTurnParams& params() const { return params_; }

  // The transition distance from sample i of connection a to sample j of
  // connection b of `patch` (what the search compares with the threshold);
  // both need a next sample.
  double distance(int patch, int a, int i, int b, int j) const;

 private:
  // Per tabled patch: every target sample (connection, index) bucketed by
  // ground point and heading.
  struct Place {  // what the scan reads for every target (16 bytes: the scan streams these)
    float x, y, yaw;         // ground point, heading
    std::int32_t exit_side;  // its connection's exit * 4 + the exit's side & 3 (turns lead out through
                             // another exit than A's; the nearest is kept per side)
  };
  struct Target {  // the rest of a sample a turn may lead to, read only for those within the tolerances
    float vx, vy;  // velocity in the heading frame [m/s]
    std::int32_t conn, sample;
    std::int32_t frame;  // the library frame played, -1 when the next played frame is not frame + 1
  };
  struct Found {  // one turn point's turns: per side, searched or not, and the nearest found
    std::uint8_t searched = 0, have = 0;  // side masks
    SegmentTurn best[4];
  };
  struct Buckets {
    int split = 1;                 // buckets are 1 / split of a tolerance wide (position and heading)
    std::int64_t heading_bins = 1;  // heading bins over the circle (each at least 1 / split of the tolerance)
    std::vector<Place> place;    // sorted by bucket
    std::vector<Target> target;  // the same order
    std::unordered_map<std::int64_t, std::pair<std::int32_t, std::int32_t>> range;  // bucket -> [begin, end) of both
  };
  void bucket_patch(int patch);
  // The search of the sides in `sides` not yet in f.searched, into f;
  // keep_terms = false computes every distance afresh (the reference).
  void search(int patch, int conn, int i, bool keep_terms, int sides, Found& f);
  static SegmentTurnList list_of(const Found& f, int sides);  // f's turns on `sides`, nearest first
  // D^2 from features fa to the sample playing library frame f (its next
  // played frame f + 1) with ground velocity vb, stopping past lim2 as
  // frame_distance2 does, from the terms kept for f in this search.
  double kept_distance2(const FrameFeatures<float>& fa, std::int32_t f, const float* vb, double lim2);
  // One search's use of the lower bound: the turn point's projection, the
  // slack for the largest bound the search compares with, and per library
  // frame its squared gap (computed once per search).
  struct BoundQuery {
    FrameDistanceBound::Projected pa;
    double pad;  // 2 slack sqrt(largest rest) + slack^2
  };
  BoundQuery bound_query(const FrameFeatures<float>& fa);
  // Whether the lower bound alone puts the sample playing frame f (its
  // root velocity term root_term) at or past lim2.
  bool bound_says_out(const BoundQuery& q, std::int32_t f, double root_term, double lim2);
  void forget_terms();  // after a search: no frame's terms kept
  // Sample s's features (s + 1 the next played sample); `velocity` its
  // velocity_of, `scratch` holds the rates when the next played frame is not
  // the next library frame.
  FrameFeatures<float> features(const RootSample* s, const float* velocity, std::vector<float>& scratch) const;
  void velocity_of(const RootSample* s, float* v) const;  // (x, y, 0) [m/s] in s's heading frame
  void ground_velocity(const RootSample* s, const RootSample* s_next, double& vx, double& vy) const;
  std::int64_t bucket_of(const Buckets& g, const RootSample& s, int dx, int dy, int dh) const;
  // Buckets of a tolerance, or of half one where they would hold many
  // targets (fewer scanned); the ones up to `split` away that can hold a
  // target within the tolerances of s, own first.
  static constexpr int kNear[5] = {0, -1, 1, -2, 2};
  static constexpr int kMaxBucketsNear = 125;
  int buckets_near(const Buckets& g, const RootSample& s, std::int64_t* keys) const;  // keys: kMaxBucketsNear
  int split_for(const Patch& p) const;  // 2 where whole-tolerance buckets would hold many targets, else 1

  const Library* lib_;
  SegmentTurnParams params_;
  std::vector<int> joints_;       // weighted joints (default_joint_weights), the pelvis first
  std::vector<double> weights_;   // their weights
  std::vector<float> rot_;        // per library frame, per weighted joint: rotation (w, x, y, z)
  std::vector<float> rate_;       // per library frame, per weighted joint: rotation rate to frame + 1 [rad/s]
  FrameDistanceBound bound_;      // over rot_ and rate_: the cheap test before a frame's terms
  std::vector<Buckets> buckets_;  // per library patch (empty for patches not tabled)
  std::unordered_map<std::int64_t, Found> found_;  // (patch, conn, i) -> its turns
  // One search's per-frame terms (reused from search to search: no allocation once grown).
  std::vector<std::int32_t> term_slot_;   // per library frame: its slot, -1 when none kept
  std::vector<std::int32_t> term_frame_;  // per slot: the frame
  std::vector<std::int32_t> term_count_;  // per slot: terms computed (the first ones, in order)
  std::vector<double> term_prefix_;       // per slot: their sum, in order
  std::vector<double> terms_;             // per slot, per weighted joint: the term
  std::vector<std::uint32_t> gap_search_;  // per library frame: the search its gap_ is of (0 = none)
  std::vector<float> gap_;                 // per library frame: the bound's squared gap to this search's point
  std::uint32_t search_id_ = 0;
};

}  // namespace mp
