#pragma once
// The crowd: characters walking a World on library connections only.
//
// Each character is always inside one segment, started at a global frame: a
// tile connection of one cell, a bridge into or out of a prop, or a
// connection of a prop patch (World::Move). When the segment ends the
// character is in the state it leads to (World::destination) and picks its
// next move there (planning); every output frame is synthesised from the
// segment's RootSample placed in the world (World::span) and the library
// motion (synthesis, crowd_synthesis.cpp). All kinds are played alike.
//
// step(F) runs in two phases: planning advances all characters frame by
// frame in index order (avoidance needs everybody's committed segments), then
// synthesis fills the caller's arrays for each character independently, on
// `threads` threads. Output is bit-identical for the same seed, whatever the
// thread count.
#include <cstdint>
#include <memory>
#include <vector>

#include "library/patch.h"
#include "runtime/floor_root.h"
#include "runtime/layout.h"
#include "runtime/measure.h"
#include "runtime/random.h"
#include "runtime/world.h"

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
  int threads = 1;                 // [>= 1] synthesis threads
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
  MeasureParams measure_params;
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
  std::int64_t avoidance_failures = 0;   // every allowed connection came within the radius of someone
  std::int64_t close_encounters = 0;     // pairs coming within the radius (counted once per approach)
  std::int64_t close_pair_frames = 0;
  double min_distance = 1e9;       // closest two roots (pelvis ground points) ever were [m]
  std::int64_t forbidden_entries = 0;    // planned segments from a walkable cell into a forbidden one
  std::int64_t forbidden_character_frames = 0;
  std::int64_t junctions = 0, jumps = 0;  // segment starts / source-frame jumps inside segments
  std::int64_t goal_reached = 0;          // characters that reached the goal cell at least once
  std::int64_t repaints = 0, replans = 0;
  std::int64_t capacity_exceeded = 0;     // a character entered a full prop (must stay 0)
  std::int64_t prop_moves = 0;            // move_prop calls that took effect
  std::int64_t segments[4] = {0, 0, 0, 0};  // committed segments per SegKind
  std::vector<PropUseStats> props;
  MotionStats output;              // junction step/accel, foot sliding of the output
  MotionStats output_props;        // the same over frames played in bridges and prop patch connections only
};

class Crowd {
 public:
  // `lib` must outlive the crowd. Throws mp::Error for bad parameters,
  // layouts the library cannot serve, unreachable goals or spawn cells.
  // Layout props are joined to the floor by `connect` (default
  // props::connect_prop), also on move_prop.
  Crowd(const Library& lib, const Layout& layout, const CrowdParams& params, PropConnector connect = nullptr);

  int characters() const { return static_cast<int>(chars_.size()); }
  int joints() const { return J_; }
  double fps() const { return lib_->motion.fps; }
  std::int64_t frame() const { return t_; }
  const World& world() const { return world_; }
  const CrowdParams& params() const { return params_; }
  const CrowdStats& stats() const { return stats_; }
  const MotionStats& source_stats() const { return source_; }
  const MeasureSetup& measure_setup() const { return setup_; }
  void reset_stats();

  // Repaint cell (i, j); patch -1 keeps the cell's tile (or the layout's
  // default for a cell that had none). Characters inside a segment finish
  // it and re-plan at the next entry. Throws and changes nothing if the new
  // layout cannot be served.
  void repaint(int i, int j, CellType type, int patch = -1);
  void set_goal(int cell);
  // Move layout prop i (new links from the connector). Characters inside
  // the old placement finish there (it stays until they have left); nobody
  // enters it any more. Throws and changes nothing when the prop cannot be
  // connected there or the world would have no safe state.
  void move_prop(int i, double x, double y, double yaw);
  // Characters inside prop i now (bridge in committed .. bridge out ended).
  int prop_inside(int i) const { return inside_[static_cast<size_t>(i)]; }

  // Advance `frames` output frames. rotations: characters x frames x joints x 4
  // (joint 0 = world orientation, others local), root_positions: characters x
  // frames x 3, both caller-owned and row-major; either may be null (stats only).
  void step(int frames, float* rotations, float* root_positions);

  // Cell each character's current segment is in, and its ground position now.
  int character_cell(int k) const { return chars_[static_cast<size_t>(k)].seg.move.cell; }
  SegKind character_segment_kind(int k) const { return chars_[static_cast<size_t>(k)].seg.move.kind; }
  void ground_position(int k, double* xy) const;
  // Planning and synthesis state per character, measured on the state held
  // (crowd_memory.cpp); excludes the caller's output arrays.
  std::size_t bytes_per_character() const;

 private:
  struct Segment {
    Move move;
    std::int64_t start = 0;  // global frame of its first sample
  };
  struct Character {
    Segment seg;
    std::int64_t seg_end = 0;  // frame after the segment's last sample (cached: no pointer chase per frame)
    std::int32_t entering = -1;      // cell counted in entering_ for this segment
    std::int32_t entered_part = -1;  // inside a prop: the part its bridge in led to
    std::int32_t seeking = -1;       // layout prop it heads for, -1 none (counted in seekers_)
    // Ground box of the committed segment, extrapolated avoid_horizon frames
    // past its end as avoidance does [m]: min x, min y, max x, max y.
    double box[4] = {0, 0, 0, 0};
    std::vector<std::uint8_t> asked; // per layout prop: decided already within its radius
    SplitMix64 rng;
    bool reached_goal = false;
  };
  // Per-character synthesis state (contiguous per character).
  struct Blend {
    std::int32_t prev_frame = -2;   // library frame played at the previous output frame
    std::int32_t out_count = 0;     // output frames since the state was (re)started
    bool active = false;
    float age = 0;
    std::vector<float> prev, prev2;       // J x 4 last two output rotations (slot 0: pelvis world)
    float prev_pos[3] = {0, 0, 0}, prev2_pos[3] = {0, 0, 0};  // pelvis world position
    float prev_root[4] = {1, 0, 0, 0};    // joint 0 world rotation output last frame
    std::vector<float> off_x, off_v;      // (J + 1) x 3: rotation offsets, then root position offset
    // Floor-reference root: heading correction output at the last two frames, its offset and offset velocity.
    float prev_turn = 0, prev2_turn = 0, turn_x = 0, turn_v = 0;
    Meter meter;
  };

  void spawn();
  void plan_frame(std::int64_t t);
  void commit(int k, Segment s);
  Segment choose(int k, int state, std::int64_t t);
  bool conflicts(int k, const Move& m, std::int64_t t, double* min_d) const;
  bool has_room(int slot) const;
  bool has_room_instance(int instance) const;
  // A bridge into a row at one end while somebody who entered elsewhere is still crossing it.
  bool oncoming(const Move& bridge_in) const;
  // Room for one more character heading for the prop: those inside plus
  // those already heading for it stay within its capacity.
  bool has_room_to_seek(int instance) const;
  void set_seeking(Character& ch, int instance);
  void segment_box(const Move& m, double* box) const;
  void drop_vacated_slots();
  void world_xy(const Segment& s, std::int64_t t, double& x, double& y) const;
  void measure_distances(std::int64_t t);
  void refresh_pending_empty();
  std::vector<std::uint8_t> occupied() const;
  float floor_root_turn(Blend& b, const SampleSpan& sp, int i, bool discontinuous, bool smooth, float y, float dt,
                        float eydt) const;
  void synthesize(int k0, int k1, std::int64_t t0, int frames, float* rotations, float* roots, MotionStats& out,
                  MotionStats& out_props,
                  std::int64_t* jumps) ;

  const Library* lib_;
  CrowdParams params_;
  World world_;
  int J_ = 0;
  std::int64_t t_ = 0;
  std::vector<Character> chars_;
  std::vector<Blend> blend_;
  std::vector<std::vector<std::int32_t>> cell_chars_;  // characters whose segment is in each cell
  std::vector<std::int32_t> entering_;                 // characters committed to enter each cell
  std::vector<std::vector<Segment>> window_;           // per character: segments of the current step window
  std::vector<std::uint64_t> close_prev_, close_now_;
  std::vector<double> pos_now_;  // characters x 2: ground positions of the frame being measured
  CrowdStats stats_;
  MeasureSetup setup_;
  FloorRoot floor_root_;  // joint 0 follows the character when it is a floor reference
  MotionStats source_;
  int default_patch_ = -1;
  PropConnector connect_;
  std::vector<std::int32_t> inside_;       // per layout prop
  std::vector<std::int32_t> slot_inside_;  // per World slot
  std::vector<std::int32_t> seekers_;      // per layout prop: characters heading for it
  std::vector<std::int32_t> prop_chars_;   // characters on a bridge or prop patch segment, ascending
  std::vector<std::int32_t> bucket_begin_, bucket_;  // measure_distances: characters by the cell they stand in
};

}  // namespace mp
