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
// frame with the result of index order (avoidance needs everybody's
// committed segments; a frame's decisions may be proposed on threads and
// committed in index order, crowd_plan.cpp);
// then synthesis fills the caller's arrays for each character independently,
// on `threads` threads (crowd_step.cpp). Output is bit-identical for the
// same seed, whatever the thread count.
#include <cstdint>
#include <memory>
#include <vector>

#include "common/parallel.h"
#include "library/floor_root.h"
#include "library/layout.h"
#include "library/patch.h"
#include "runtime/crowd_avoidance.h"
#include "runtime/crowd_encounters.h"
#include "runtime/crowd_params.h"
#include "runtime/crowd_synthesis.h"
#include "runtime/measure.h"
#include "runtime/random.h"
#include "runtime/spawn_pool.h"
#include "runtime/world.h"

namespace mp {

class Crowd {
 public:
  // `lib` must outlive the crowd. Throws mp::Error for bad parameters,
  // layouts the library cannot serve, unreachable goals or spawn cells.
  // Layout props are joined to the floor by `connect` (world.h
  // PropConnector; required when the layout has props), also on move_prop.
  Crowd(const Library& lib, const Layout& layout, const CrowdParams& params, PropConnector connect = nullptr);

  int characters() const { return static_cast<int>(chars_.size()); }
  int joints() const { return J_; }
  double fps() const { return lib_->motion.fps; }
  std::int64_t frame() const { return t_; }
  const World& world() const { return world_; }
  // The world character k plans in: its style's tiles on the shared layout
  // (world() when no style weights are given).
  const World& world_of(int k) const {
    const std::int32_t w = style_world_[chars_style_[static_cast<size_t>(k)]];
    return w < 0 ? world_ : style_worlds_[static_cast<size_t>(w)];
  }
  // The world of style weight i: world() when the style plays the layout's
  // own tiles (and uses its props), else its own, where the props are
  // obstacles only (crowd_styles.h obstacle_links).
  const World& style_world(int i) const {
    const std::int32_t w = style_world_[static_cast<size_t>(i)];
    return w < 0 ? world_ : style_worlds_[static_cast<size_t>(w)];
  }
  // Index into params().style_weights of character k's style (0 without weights).
  int character_style(int k) const { return chars_style_[static_cast<size_t>(k)]; }
  const CrowdParams& params() const { return params_; }
  const CrowdStats& stats() const { return stats_; }
  const MotionStats& source_stats() const { return source_; }
  // The prop takes the layout's props play (their patch connections,
  // measured as source_stats is; empty without props): with source_stats
  // the yardstick of prop junctions (measure.h joined_source).
  const MotionStats& prop_source_stats() const { return prop_source_; }
  const MeasureSetup& measure_setup() const { return synth_->setup(); }
  const FootLockSetup& synthesis_foot_lock() const { return synth_->foot_lock(); }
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
  // poses_for (null = everybody): the characters posed this step, row r of
  // the arrays = character (*poses_for)[r] (unique indices, any order); all
  // characters are planned alike. A character posed in every step so far
  // gets exactly the poses of an everybody run; one left out of a step
  // restarts its blending (its synthesis state is freed) and starts from its
  // source pose the next time it is posed. Throws (nothing done) on a bad index.
  void step(int frames, float* rotations, float* root_positions,
            const std::vector<std::int32_t>* poses_for = nullptr);

  // Cell each character's current segment is in, and its ground position now.
  int character_cell(int k) const { return chars_[static_cast<size_t>(k)].seg.move.cell; }
  // Library patch of that segment (a tile, a prop patch; -1 for a bridge).
  int character_patch(int k) const {
    const Move& m = chars_[static_cast<size_t>(k)].seg.move;
    return m.kind == SegKind::Tile || m.kind == SegKind::Patch ? m.patch : -1;
  }
  SegKind character_segment_kind(int k) const { return chars_[static_cast<size_t>(k)].seg.move.kind; }
  const Move& character_move(int k) const { return chars_[static_cast<size_t>(k)].seg.move; }
  // The turn tables (null while CrowdParams::segment_turns is off).
  const SegmentTurns* segment_turns() const { return turns_.get(); }
  // Library motion frame character k played at the last output frame (-2 before any),
  // so a bake can store the library's motion once and each character as frame ranges of it.
  std::int32_t played_frame(int k) const { return synth_->played_frame(k); }
  void ground_position(int k, double* xy) const;
  // Planning and synthesis state per character, measured on the state held
  // (crowd_memory.cpp); excludes the caller's output arrays.
  std::size_t bytes_per_character() const;

 private:
  using Segment = CrowdSegment;
  struct Character {
    Segment seg;
    std::int32_t entering = -1;      // cell counted in entering_ for this segment
    std::int32_t entered_part = -1;  // inside a prop: the part its bridge in led to
    std::int32_t seeking = -1;       // layout prop it heads for, -1 none (counted in seekers_)
    std::vector<std::uint8_t> asked; // per layout prop: decided already within its radius
    SplitMix64 rng;
    bool reached_goal = false;
  };
  // What one decision counted (added to stats_ when it is taken) and the
  // cells whose character lists its avoidance checks read.
  struct DecisionLog {
    std::int64_t decisions = 0, avoidance_failures = 0, prop_block_escapes = 0, dead_ends = 0;
    CellRect read;
  };
  // Decisions of a frame made on threads (crowd_plan.cpp): per decider its
  // proposal, log and state before, and per cell the last frame whose
  // commits changed its list (reused frame to frame).
  struct FramePlan {
    std::vector<std::int32_t> deciders;
    std::vector<Segment> proposal;
    std::vector<DecisionLog> log;
    std::vector<Character> before;
    std::vector<std::uint8_t> proposed;
    std::vector<std::int64_t> cell_changed;
    // This frame's list changes: per changed cell the first (cell_first),
    // each with the box of the entry removed or added and the next of its cell.
    struct Change {
      double box[4];
      std::int32_t next;
    };
    std::vector<std::int32_t> cell_first;
    std::vector<Change> changes;
    std::int64_t frame = 0;  // stamp of the frame being committed
    int in_order_frames = 0;  // frames to plan in order before threads are tried again
    std::size_t held_bytes() const;
  };
  struct Option;   // a move on offer with its cost (crowd.cpp)
  struct SpawnGrid;  // starts placed so far, by cell (crowd.cpp)
  struct Context;  // what the state a character decides in is like (crowd.cpp)

  void check_params() const;
  void check_library() const;
  void make_style_worlds();
  // Every world gets the same cells (each with its style's tiles), all or nothing.
  void set_cells_everywhere(const std::vector<Cell>& cells, const std::vector<std::uint8_t>& occupied);
  SpawnPool spawn_pool(const World& w, bool goal) const;
  void spawn();
  int spawn_state(Character& ch, int k, const SpawnPool& anywhere, bool goal,
                  SpawnGrid& starts);
  void plan_frame(std::int64_t t);
  void commit(int k, Segment s);
  // Planning (crowd.cpp): the next segment of character k in state s at
  // frame t. Its counts go to `log`, not to stats_, so decisions can be
  // made on threads (crowd_plan.cpp); choose_counted adds them to stats_.
  Segment choose(int k, int state, std::int64_t t, DecisionLog& log);
  Segment choose_counted(int k, int state, std::int64_t t);
  void add_to_stats(const DecisionLog& log);
  // One frame's decisions (crowd_plan.cpp).
  Segment decide(int k, std::int64_t t, DecisionLog& log);
  Segment decide_counted(int k, std::int64_t t);
  void commit_decision(int k, const Segment& next);
  void decide_in_order(std::int64_t t);
  bool can_decide_on_threads() const;
  void decide_on_threads(std::int64_t t);
  // The crowd's threads (params_.threads of them, the caller's included),
  // started by the first step that needs them and kept until the crowd goes
  // (crowd_step.cpp): planning's proposals and the synthesis chunks run on it.
  ThreadPool& pool();
  bool read_cells_changed(const CellRect& read) const;
  void note_change(int cell, const double* box);
  Context context(int k, int state);
  // w: the character's world (its style's states and props).
  int decide_seeking(Character& ch, const World& w, int state);
  void gather_options(Character& ch, const Context& cx, std::vector<Option>& options, std::vector<Option>& bridges,
                      bool ignore_props = false);
  // Heading for a prop and at one of its bridges: true with the bridge to take now, else the one that came closest.
  bool seek_bridge(int k, const Context& cx, std::vector<Option>& bridges, std::int64_t t, Move& take,
                   const Option*& closest, double& closest_d, DecisionLog& log) const;
  Move pick_option(int k, const Context& cx, std::vector<Option>& options, const Option* bridge_pick, double bridge_d,
                   std::int64_t t, DecisionLog& log);
  [[noreturn]] void dead_end(int k, const Context& cx, DecisionLog& log);
  // Turns inside a segment (crowd_turns.cpp): every character at a turn
  // point of its tile connection at frame t leaves it when that is called for.
  void make_turns();
  void consider_turns(std::int64_t t);
  bool try_turn(int k, std::int64_t t);
  bool conflicts(int k, const Move& m, std::int64_t t, double* min_d, CellRect* read,
                 double give_up = -std::numeric_limits<double>::infinity()) const {
    return avoidance_.conflicts(world_of(k), k, m, t, min_d, false, std::numeric_limits<std::int64_t>::min(), give_up,
                                read);
  }
  bool has_room(int slot) const;
  bool has_room_instance(int instance) const;
  // A bridge into a row at one end while somebody who entered elsewhere is still crossing it.
  bool oncoming(const Move& bridge_in) const;
  // Room for one more character heading for the prop: those inside plus
  // those already heading for it stay within its capacity.
  bool has_room_to_seek(int instance) const;
  void set_seeking(Character& ch, int instance);
  void drop_vacated_slots();
  void world_xy(const Segment& s, std::int64_t t, double& x, double& y) const;
  void measure_distances(std::int64_t t);
  void refresh_pending_empty();
  std::vector<std::uint8_t> occupied() const;
  void check_pose_subset(const std::vector<std::int32_t>& ks) const;
  // Synthesis of a step (crowd_step.cpp), ks null: everybody, row k = character k.
  void begin_synthesis(float* rotations, float* root_positions, const std::vector<std::int32_t>* ks);
  void synthesize(std::int64_t t0, int frames, float* rotations, float* root_positions,
                  const std::vector<std::int32_t>* ks);

  const Library* lib_;
  CrowdParams params_;
  World world_;
  // Styles: per style weight the world its characters plan in (-1 world_,
  // else an index into style_worlds_: the layout with that style's tiles),
  // and per character its style. A tile move names its cell and patch, so
  // its span is the same in every world: avoidance, encounters and synthesis
  // read spans from world_. A style world with props holds them as obstacles
  // only (no bridges, crowd_styles.h obstacle_links), so every bridge and
  // prop patch move is the base world's.
  std::vector<World> style_worlds_;
  std::vector<std::int32_t> style_world_{-1};
  std::vector<std::uint8_t> chars_style_;
  int J_ = 0;
  std::int64_t t_ = 0;
  std::vector<Character> chars_;
  std::vector<std::int64_t> seg_end_;  // per character: frame after its segment's last sample (scanned every frame)
  std::vector<std::int32_t> entering_;                 // characters committed to enter each cell
  std::vector<std::vector<Segment>> window_;           // per posed character: segments of the current step window
  bool posing_ = false;                                // this step synthesises (poses or motion statistics)
  std::vector<std::uint8_t> posed_;                    // per character: posed this step (empty: everybody)
  Avoidance avoidance_{0, 0, 0.0, 1, 0};               // where everybody's committed segment is
  EncounterMeter encounters_{0.0};
  std::unique_ptr<ThreadPool> pool_;                   // null until a step needs threads (pool())
  std::unique_ptr<PoseSynthesis> synth_;
  CrowdStats stats_;
  MotionStats source_, prop_source_;
  int default_patch_ = -1;
  PropConnector connect_;
  std::vector<std::int32_t> inside_;       // per layout prop
  std::vector<std::int32_t> slot_inside_;  // per World slot
  std::vector<std::int32_t> seekers_;      // per layout prop: characters heading for it
  std::unique_ptr<SegmentTurns> turns_;    // null while segment turns are off
  FramePlan plan_;                         // scratch of decide_on_threads
};

}  // namespace mp
