#pragma once
// Connecting a placed prop into the tiled floor (docs/technique.md step 6,
// docs/props.md "Connecting a placed patch"): the step
// that runs every time the artist places or moves a prop. Produces the
// runtime's hand-over (library/prop_links.h):
//   * parts: where the patch (or each part of a row) lies in the world;
//   * blocked: floor tile connections whose root path comes within
//     `clearance` of the prop's solid (Patch::solid), per cell;
//   * bridges in: a prefix of a floor tile connection, from its tile entry
//     up to a sample near a patch entry whose pose is similar to the entry's
//     pose, bent by the tile builder's linear edit so it ends exactly on the
//     entry (edit 0 at the tile entry, full at the cut);
//   * bridges out: the mirror, a suffix of a tile connection from a sample
//     near a patch exit (full edit there, exactly on the exit) to its tile
//     exit (edit 0).
// Only portals on the outer faces of a row (all faces of a single prop)
// meet the floor. Bridge samples keep their pelvis path out of every part's
// solid grown by `clearance` and every joint `joint_clearance` outside
// every solid box; tile connections whose joints come that close are
// blocked too. When a direction finds no bridge, its thresholds are widened
// within stated bounds (ConnectParams::widen_*); PropLinks::report records
// the values used and, when still none, why (closest pose found per portal)
// and what would help. Each tile connection offers one cut per portal (its cheapest
// sample near it); per (cell, tile entry (in) or tile exit (out), part,
// portal) the cheapest bridge is kept (cost = edit relative to its tolerance + pose
// distance relative to the threshold).
//
// A function of its inputs (fast enough to run on every move:
// docs/props.md gives the measured times). What is worth keeping between
// calls (each floor tile's spatial index, the library motion's joint
// positions, each frame's joints at a prop's box heights) lives in a
// ConnectCache the caller owns and passes in
// (props/connect_cache.h); nothing is process-wide.
#include <vector>

#include "library/layout.h"
#include "library/patch.h"
#include "library/prop_links.h"

namespace mp::props {

class ConnectCache;  // props/connect_cache.h

struct ConnectParams {
  // Linear edit model of the tile builder (tiles/tile_params.h): a bridge of
  // root arc length L may move its end by at most
  // min(max_position_edit, position_edit_per_metre * L) and turn it by at most
  // min(max_heading_edit, heading_edit_per_metre * L).
  double max_position_edit = 0.15;       // [m] [>= 0]
  double position_edit_per_metre = 0.1;  // [m / m] [>= 0]
  double max_heading_edit = 0.35;        // [rad] [>= 0]
  double heading_edit_per_metre = 0.25;  // [rad / m] [>= 0]
  // Pose test at the cut: the distance between the bridge's frame there and
  // the portal's pose_frame (LibraryMotion frames) must be below
  // pose_threshold, in the unit of pose_metric:
  //   Positions (default): weighted RMS distance of the joint positions in
  //     the pelvis ground frame (root height included) [m]; blind to the
  //     twist of a bone about itself, which retargeting does not carry over.
  //   Rotations: similarity.h's weighted joint-rotation distance without the
  //     velocity terms (library frames are not consecutive) [weighted rad];
  //     the tile builder's similarity default is 0.15. For props captured on
  //     the tiles' own skeleton.
  // Measured on the real merged library (docs/props.md): retargeted prop
  // portals lie 0.93-1.4 weighted rad from every walk frame in rotations but
  // 0.07-0.2 m in positions (neighbouring walk frames: 0.02 m), hence the
  // default 0.2 m; with Rotations use ~0.3.
  enum class PoseMetric { Rotations, Positions };
  PoseMetric pose_metric = PoseMetric::Positions;
  double pose_threshold = 0.2;  // [m, or weighted rad with Rotations] [> 0]
  // Per-joint weights of either distance, one per skeleton joint [1] [>= 0];
  // empty = similarity.h's defaults (default_joint_weights; joints above the
  // pelvis never count).
  std::vector<double> joint_weights;
  // Root samples (the pelvis on the ground) of floor connections closer
  // than this to a solid's footprint block those connections, and bridge
  // samples must stay at least this far from it [m] [>= 0].
  double clearance = 0.1;
  // Every joint (feet first) of every bridge frame and of every floor tile
  // connection frame near the prop must stay this far outside every box of
  // the prop's solid_boxes() (library/patch.h); a tile connection with a
  // frame closer is blocked like one through the solid [m] [>= 0].
  double joint_clearance = 0.02;
  // Bridges shorter than this (root arc length) are not made [m] [>= 0].
  double min_length = 0.3;
  // When no bridge leads into the patch (or none out of it) at the values
  // above, the search is repeated for that direction with pose_threshold
  // and the four edit tolerances scaled up in `widen_steps` equal steps, up
  // to pose_threshold x widen_pose_factor and the edit tolerances x
  // widen_edit_factor (defaults: 0.2 -> 0.4 m; 0.15 -> 0.225 m, 0.35 ->
  // 0.525 rad). The first step that finds a bridge is kept and recorded in
  // PropLinks::report; 0 steps = never widen. [>= 0, factors >= 1]
  int widen_steps = 3;
  double widen_pose_factor = 2.0;
  double widen_edit_factor = 1.5;
  // Bridge search over the library's motion (the paper's "find connecting
  // motions as in the tile algorithm"): a portal left with fewer than
  // `motion_search_below` one-cut bridges (after widening) also gets
  // two-piece bridges. Piece 1: the samples of a tile connection around a
  // frame like the portal's pose (the `motion_candidates` closest frames of
  // the tile under the portal, below pose_threshold), placed rigidly so
  // that frame lands on the portal, followed back (out: forward) up to
  // `motion_search_length` of root arc. Piece 2: a floor connection's prefix
  // (out: suffix) from (to) its tile end, bent by the linear edit within its
  // tolerance onto a sample of piece 1 whose pose is closer than
  // pose_threshold (the jump). Only (cell, tile entry or exit, portal)
  // triples without a one-cut bridge get one, so no bridge is ever lost;
  // the cheapest are kept until the portal has motion_search_below.
  // 0 = never search. [>= 0; candidates in [1, 1000]; length > 0]
  int motion_search_below = 8;
  int motion_candidates = 8;
  double motion_search_length = 2.0;  // [m]
  // Keep at most this many bridges per patch portal (cheapest first);
  // 0 = all (one per (cell, tile entry or tile exit) pair). [>= 0]
  int max_bridges_per_portal = 0;
  // Threads of the blocked pass's joint tests (common/parallel.h
  // thread_count: 0 = every hardware thread); the links are the same for
  // any count. [>= 0]
  int threads = 0;
};

// Throws mp::Error naming the instance when it is bad: patch index not a
// Prop patch or a row's lower end (followed by its middle and upper end),
// periods < 0, a non-finite pose, a patch that does not play the library's
// skeleton (portal pose frames outside the motion), a prop that does not
// lie on the layout's floor; and for bad parameters. The layout is
// validated (Layout::validate).
// `cache` keeps the tile indexes and the joint-position table for the next
// call (one per thread); the overload without one builds them for this call.
PropLinks connect_prop(const Library& lib, const Layout& layout, const PropInstance& inst, const ConnectParams& params,
                       ConnectCache& cache);
PropLinks connect_prop(const Library& lib, const Layout& layout, const PropInstance& inst,
                       const ConnectParams& params = {});

// The parts of an instance alone (no search): what connect_prop returns in
// PropLinks::parts. Same checks on the instance.
std::vector<PlacedPart> place_parts(const Library& lib, const PropInstance& inst);

// The open-side mask of every cell as World computes it (bit s set when the
// neighbour across side s is present and holds the same tile); 0 for empty cells.
std::vector<int> cell_masks(const Layout& layout);

void validate_connect_params(const ConnectParams& p);

}  // namespace mp::props
