#pragma once
// What a Crowd (crowd.h) is asked to do (CrowdParams, units in brackets) and
// what it reports (CrowdStats, PropUseStats).
#include <cstdint>
#include <vector>

#include "runtime/crowd_styles.h"
#include "runtime/foot_lock.h"
#include "runtime/measure.h"
#include "runtime/segment_turns.h"

namespace mp {

enum class Behaviour : std::uint8_t { Wander = 0, Goal = 1 };

struct CrowdParams {
  int characters = 1;              // [>= 1]
  std::uint64_t seed = 0;
  double avoidance_radius = 0.4;   // [m, >= 0] keep roots this far apart where an alternative exists; 0 = off
  double encounter_radius = -1;    // [m] a "close encounter" in the stats; < 0 = avoidance_radius, or 0.4 when off
  Behaviour behaviour = Behaviour::Wander;
  int goal_cell = -1;              // cell index (j * width + i) for Behaviour::Goal
  std::vector<int> spawn_cells;    // character k spawns in spawn_cells[k % size]; empty = anywhere
  int goal_detour = 1;             // [connections, >= 0] longer routes allowed to avoid someone
  int avoid_stride = 2;            // [frames, >= 1] check the avoidance radius every n-th frame
  int avoid_horizon = 12;          // [frames, >= 0] look past a committed segment's end (extrapolated)
  double blend_halflife = 0.07;    // [s, >= 0] half-life of the decaying offset at junctions/jumps; 0 = no smoothing
  bool measure = true;             // junction and foot-sliding statistics (one FK per character-frame)
  int threads = 1;                 // [>= 1] synthesis threads; also per-frame measurement from 16,384 characters on
  // Props: in a seat/box (Prop) patch a character picks, among the allowed
  // connections, the one whose duration is closest to stay_seconds x a
  // random factor in [0.5, 1.5) (so stays vary); 0 = uniform choice.
  double stay_seconds = 3.0;       // [s, >= 0]
  // A wandering character coming within this many tile connections of a
  // free prop's bridge in (World::prop_distance) decides once, with the
  // prop's use_probability, whether to use it; if so it heads for it (the
  // connections that bring it closer) and takes the bridge; if not, it does
  // not ask again before it has left that radius. 0 = only where a bridge
  // starts. [connections, 0 .. World::kPropReach]
  int prop_attraction = 4;
  // Walking styles (crowd_styles.h): each character keeps one of these
  // styles, drawn by weight from the seed, and plays that style's tile in
  // every cell whose type has one. Empty = every character plays the
  // layout's own tiles (as before styles).
  std::vector<StyleWeight> style_weights;
  MeasureParams measure_params;
  FootLockParams foot_lock;        // planted feet held in place (on by default; foot_lock.h)
  // Turns inside a segment (segment_turns.h, crowd_turns.cpp): a character
  // may leave its tile connection mid-way for another of the same tile when
  // a repaint, the goal or avoidance calls for it. Off = exactly the
  // behaviour without turns.
  bool segment_turns = false;
  SegmentTurnParams segment_turn_params;
};

// Use of one layout prop (index = Layout::props).
struct PropUseStats {
  std::int64_t uses = 0;                 // bridges in taken
  std::int64_t patch_connections = 0;    // patch connections played inside
  std::int64_t crossings[2] = {0, 0};    // rows: entered at the lower end and left at the upper, and back
  std::int64_t full = 0;                 // a bridge in was on offer but the prop was full
  std::int32_t max_inside = 0;           // most characters inside at once
};

struct CrowdStats {
  std::int64_t frames = 0, character_frames = 0;
  double seconds = 0;              // wall time inside step()
  double planning_seconds = 0, synthesis_seconds = 0;
  std::int64_t decisions = 0;
  std::int64_t dead_ends = 0;      // a character found no connection at all (must stay 0)
  std::int64_t prop_block_escapes = 0;  // walked out through a connection a moved prop blocks (no other way)
  std::int64_t avoidance_failures = 0;   // every allowed connection came within the radius of someone
  // Decisions proposed on threads (crowd_plan.cpp), and of those the ones
  // made again in order because a commit before them changed what they read.
  std::int64_t decisions_on_threads = 0, decisions_redone = 0;
  std::int64_t close_encounters = 0;     // pairs coming within the radius (counted once per approach)
  std::int64_t close_pair_frames = 0;
  double min_distance = 1e9;       // closest two roots (pelvis ground points) ever were [m]
  std::int64_t forbidden_entries = 0;    // planned segments from a walkable cell into a forbidden one
  std::int64_t forbidden_character_frames = 0;
  std::int64_t junctions = 0, jumps = 0;  // segment starts / source-frame jumps inside segments
  std::int64_t goal_reached = 0;          // characters that reached the goal cell at least once
  std::int64_t repaints = 0, replans = 0;
  std::int64_t segment_turns = 0;         // turns taken inside a segment (CrowdParams::segment_turns)
  std::int64_t capacity_exceeded = 0;     // a character entered a full prop (must stay 0)
  std::int64_t prop_moves = 0;            // move_prop calls that took effect
  std::int64_t segments[4] = {0, 0, 0, 0};  // committed segments per SegKind
  std::vector<PropUseStats> props;
  MotionStats output;              // junction step/accel, foot sliding of the output
  MotionStats output_props;        // the same over frames played in bridges and prop patch connections only
  // The same per segment kind (measure.h kMotionKinds: tile connections,
  // bridges in and out, prop patch connections, and transition tiles' among
  // the tiles'); `unlocked*`: the output before foot locking (measured only
  // while locking is on).
  MotionStats output_kind[kMotionKinds], unlocked, unlocked_kind[kMotionKinds];
  std::int64_t locked_leg_frames = 0;    // leg-frames the foot lock moved
};

}  // namespace mp
