// Crowd construction, spawning and planning (phase 1 of step(),
// crowd_step.cpp); the parts it composes: avoidance (crowd_avoidance.h),
// encounter measurement (crowd_encounters.h) and pose synthesis
// (crowd_synthesis.h, phase 2).
#include "runtime/crowd.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>

#include "common/error.h"
#include "common/limits.h"

namespace mp {

namespace {
// A spawn_cells entry that lets its character start anywhere, as with no
// spawn cells (a share of a crowd placed, the rest free: motionpatch.spawn_share).
constexpr int kSpawnAnywhere = -1;

std::string cell_name(const Layout& l, int c) {
  return "(" + std::to_string(c % l.width) + ", " + std::to_string(c / l.width) + ")";
}

// The patches the world's props are made of (every part of every slot), ascending, once each.
std::vector<int> prop_patches(const World& w) {
  std::vector<int> out;
  for (int s = 0; s < w.slot_count(); ++s)
    for (const PlacedPart& part : w.props().slot(s).links.parts) out.push_back(part.patch);
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}
}  // namespace

Crowd::Crowd(const Library& lib, const Layout& layout, const CrowdParams& params, PropConnector connect)
    : lib_(&lib),
      params_(params),
      world_(lib, layout, connect),
      connect_(std::move(connect)) {
  check_params();
  if (params_.encounter_radius < 0) params_.encounter_radius = params.avoidance_radius > 0 ? params.avoidance_radius : 0.4;
  check_library();
  J_ = lib.motion.skeleton.size();
  for (const Cell& c : world_.layout().cells)
    if (c.type != CellType::Empty) {
      default_patch_ = c.patch;
      break;
    }
  if (params.behaviour == Behaviour::Goal) {
    require(params.goal_cell >= 0, "behaviour 'goal' needs a goal cell");
    world_.set_goal(params.goal_cell);
  } else if (params.goal_cell >= 0) {
    world_.set_goal(params.goal_cell);
  }
  make_style_worlds();
  for (int c : params.spawn_cells)
    require(c == kSpawnAnywhere || (c >= 0 && c < world_.cell_count() && world_.present(c)),
            "spawn cell index " + std::to_string(c) + " is outside the layout or empty");
  const int n = world_.cell_count();
  avoidance_ = Avoidance(params.characters, n, params.avoidance_radius, params.avoid_stride, params.avoid_horizon, &lib);
  encounters_ = EncounterMeter(params_.encounter_radius);
  entering_.assign(static_cast<size_t>(n), 0);
  inside_.assign(static_cast<size_t>(world_.prop_count()), 0);
  seekers_.assign(static_cast<size_t>(world_.prop_count()), 0);
  slot_inside_.assign(static_cast<size_t>(world_.slot_count()), 0);
  stats_.props.assign(static_cast<size_t>(world_.prop_count()), PropUseStats{});
  synth_ = std::make_unique<PoseSynthesis>(lib, params.measure_params, params.characters, params.blend_halflife,
                                           params.measure, params.foot_lock);
  if (params.measure) {
    source_ = measure_source(lib, synth_->setup());
    prop_source_ = measure_source(lib, synth_->setup(), prop_patches(world_));
  }
  if (params.segment_turns) make_turns();
  spawn();
}

void Crowd::check_params() const {
  const CrowdParams& params = params_;
  require(params.characters >= 1 && params.characters <= limits::kMaxCharacters,
          "characters must be from 1 to " + std::to_string(limits::kMaxCharacters) + ", got " +
              std::to_string(params.characters));
  require(std::isfinite(params.avoidance_radius) && params.avoidance_radius >= 0,
          "avoidance_radius must be >= 0 metres");
  require(std::isfinite(params.blend_halflife) && params.blend_halflife >= 0, "blend_halflife must be >= 0 seconds");
  require(std::isfinite(params.foot_lock.release) && params.foot_lock.release >= 0 && params.foot_lock.release <= 10,
          "foot_lock_release must be from 0 to 10 seconds");
  require(std::isfinite(params.foot_lock.start_speed) && params.foot_lock.start_speed >= 0 &&
              params.foot_lock.start_speed <= 100,
          "foot_lock_start_speed must be from 0 (no limit) to 100 leg lengths per second");
  require(params.avoid_stride >= 1, "avoid_stride must be >= 1");
  require(params.avoid_horizon >= 0, "avoid_horizon must be >= 0 frames");
  require(params.goal_detour >= 0, "goal_detour must be >= 0");
  require(params.threads >= 1, "threads must be >= 1");
  require(std::isfinite(params.stay_seconds) && params.stay_seconds >= 0, "stay_seconds must be >= 0 seconds");
  require(params.prop_attraction >= 0 && params.prop_attraction <= World::kPropReach,
          "prop_attraction must be in [0, " + std::to_string(World::kPropReach) + "] connections");
}

namespace {
bool same_cells(const std::vector<Cell>& a, const std::vector<Cell>& b) {
  for (size_t c = 0; c < a.size(); ++c)
    if (a[c].type != b[c].type || a[c].patch != b[c].patch) return false;
  return a.size() == b.size();
}
}  // namespace

void Crowd::make_style_worlds() {
  chars_style_ = assign_styles(*lib_, params_.style_weights, params_.characters, params_.seed);
  if (params_.style_weights.empty()) return;
  style_world_.assign(params_.style_weights.size(), -1);
  for (size_t i = 0; i < params_.style_weights.size(); ++i) {
    const std::string& style = params_.style_weights[i].style;
    Layout l = style_layout(*lib_, world_.layout(), style);
    if (same_cells(l.cells, world_.layout().cells)) continue;  // the layout's own tiles: the base world
    for (size_t j = 0; j < style_worlds_.size() && style_world_[i] < 0; ++j)
      if (same_cells(l.cells, style_worlds_[j].layout().cells)) style_world_[i] = static_cast<std::int32_t>(j);
    if (style_world_[i] >= 0) continue;
    try {
      // Props are obstacles to a style with tiles of its own (crowd_styles.h obstacle_links).
      std::vector<PropLinks> links;
      for (const PropInstance& inst : l.props) links.push_back(obstacle_links(*lib_, l, inst, connect_));
      style_worlds_.emplace_back(*lib_, std::move(l), std::move(links));
      if (world_.goal() >= 0) style_worlds_.back().set_goal(world_.goal());
    } catch (const Error& e) {
      fail("style '" + style + "': " + e.what());
    }
    style_world_[i] = static_cast<std::int32_t>(style_worlds_.size() - 1);
  }
}

void Crowd::set_cells_everywhere(const std::vector<Cell>& cells, const std::vector<std::uint8_t>& occ) {
  if (style_worlds_.empty()) {
    world_.set_cells(cells, occ);
    return;
  }
  // Copies first: a style whose tile cannot serve the new cells changes nothing anywhere.
  std::vector<World> next = style_worlds_;
  for (size_t i = 0; i < style_world_.size(); ++i) {
    if (style_world_[i] < 0) continue;
    Layout l = world_.layout();
    l.cells = cells;
    const std::string& style = params_.style_weights[i].style;
    try {
      next[static_cast<size_t>(style_world_[i])].set_cells(style_layout(*lib_, l, style).cells, occ);
    } catch (const Error& e) {
      fail("style '" + style + "': " + e.what());
    }
  }
  world_.set_cells(cells, occ);
  style_worlds_ = std::move(next);
}

void Crowd::check_library() const {
  const LibraryMotion& mo = lib_->motion;
  require(mo.skeleton.size() > 0 && mo.frame_count() > 0 && mo.fps > 0,
          "library has no motion (no skeleton, frames or frame rate)");
  require(mo.root_offsets.size() == static_cast<size_t>(mo.frame_count()) * 3,
          "library motion: root_offsets size does not match its frames");
  // The runtime indexes samples and frames blindly in its hot loops: check them once.
  for (const Patch& p : lib_->patches) {
    if (!is_floor_patch(p.kind)) continue;
    for (const Connection& cn : p.connections)
      if (!(cn.first_sample >= 0 && cn.sample_count >= 0 &&
            static_cast<size_t>(cn.first_sample) + static_cast<size_t>(cn.sample_count) <= p.samples.size()))
        fail("library tile '" + p.name + "': a connection's samples lie outside the tile's sample list");
    for (const RootSample& s : p.samples)
      if (!(s.frame >= 0 && s.frame < mo.frame_count()))
        fail("library tile '" + p.name + "': a root sample plays frame " + std::to_string(s.frame) +
             " but the motion has " + std::to_string(mo.frame_count()) + " frames");
  }
}

void Crowd::reset_stats() {
  stats_ = CrowdStats{};
  stats_.props.assign(static_cast<size_t>(world_.prop_count()), PropUseStats{});
  encounters_.reset();
}

void Crowd::world_xy(const Segment& s, std::int64_t t, double& x, double& y) const {
  const SampleSpan sp = world_.span(s.move);
  const std::int64_t i = std::max<std::int64_t>(0, std::min<std::int64_t>(t - s.start, sp.count - 1));
  sp.world(sp.samples[i], x, y);
}

void Crowd::ground_position(int k, double* xy) const {
  world_xy(chars_[static_cast<size_t>(k)].seg, t_, xy[0], xy[1]);
}

// Starts placed so far, listed by the layout cell they lie in (clamped onto
// the grid), so a new start is checked against those within `reach` cells
// only: spawning stays linear in characters. The answer (is any earlier
// start closer than r?) is the same as checking all of them.
struct Crowd::SpawnGrid {
  SpawnGrid(const World& w, double r)
      : L(w.layout()), cs(w.cell_size()), reach(static_cast<int>(std::ceil(r / cs)) + 1),
        cells(static_cast<size_t>(L.width) * static_cast<size_t>(L.height)) {}
  int clamp_i(double x) const { return static_cast<int>(std::max(0.0, std::min(std::floor((x - L.origin_x) / cs), L.width - 1.0))); }
  int clamp_j(double y) const { return static_cast<int>(std::max(0.0, std::min(std::floor((y - L.origin_y) / cs), L.height - 1.0))); }
  void add(double x, double y) { cells[static_cast<size_t>(L.index(clamp_i(x), clamp_j(y)))].emplace_back(x, y); }
  bool clear(double x, double y, double r2) const {
    const int ci = clamp_i(x), cj = clamp_j(y);
    for (int j = std::max(0, cj - reach); j <= std::min(L.height - 1, cj + reach); ++j)
      for (int i = std::max(0, ci - reach); i <= std::min(L.width - 1, ci + reach); ++i)
        for (const auto& p : cells[static_cast<size_t>(L.index(i, j))])
          if ((p.first - x) * (p.first - x) + (p.second - y) * (p.second - y) < r2) return false;
    return true;
  }
  const Layout& L;
  double cs;
  int reach;
  std::vector<std::vector<std::pair<double, double>>> cells;
};

void Crowd::spawn() {
  const int N = params_.characters;
  chars_.resize(static_cast<size_t>(N));
  seg_end_.assign(static_cast<size_t>(N), 0);
  window_.assign(static_cast<size_t>(N), {});
  const bool goal = world_.goal() >= 0 && params_.behaviour == Behaviour::Goal;
  // Per world a character plays in (style): its safe states (that reach the goal); states differ between worlds.
  std::vector<SpawnPool> anywhere(style_worlds_.size() + 1);
  auto pool = [&](int k) -> const SpawnPool& {
    const int style = chars_style_[static_cast<size_t>(k)];
    SpawnPool& p = anywhere[static_cast<size_t>(style_world_[static_cast<size_t>(style)] + 1)];
    if (p.empty()) {
      p = spawn_pool(world_of(k), goal);
      const std::string who =
          style_worlds_.empty() ? "" : "style '" + params_.style_weights[static_cast<size_t>(style)].style + "': ";
      require(!p.empty(), who + "no entry to spawn at: no walkable route keeps walking (or reaches the goal)");
    }
    return p;
  };
  SpawnGrid starts(world_, params_.encounter_radius);
  for (int k = 0; k < N; ++k) {
    Character& ch = chars_[static_cast<size_t>(k)];
    ch.rng = SplitMix64::stream(params_.seed, static_cast<std::uint64_t>(k));
    ch.asked.assign(static_cast<size_t>(world_.prop_count()), 0);
    const int state = spawn_state(ch, k, pool(k), goal, starts);
    commit(k, choose_counted(k, state, 0));
  }
}

SpawnPool Crowd::spawn_pool(const World& w, bool goal) const { return SpawnPool(w, goal); }

int Crowd::spawn_state(Character& ch, int k, const SpawnPool& anywhere, bool goal, SpawnGrid& starts) {
  const World& w = world_of(k);
  std::vector<std::int32_t> local;
  SpawnPool local_pool;
  const SpawnPool* pool = &anywhere;
  const int cell = params_.spawn_cells.empty() ? kSpawnAnywhere
                                               : params_.spawn_cells[static_cast<size_t>(k) % params_.spawn_cells.size()];
  if (cell != kSpawnAnywhere) {
    std::vector<std::int32_t> any_live;
    for (int e = 0; e < static_cast<int>(w.patch(cell).entries.size()); ++e) {
      if (!w.live(cell, e)) continue;
      const int s = w.state(cell, e);
      any_live.push_back(s);
      if (w.safe(s) && (!goal || w.dist_goal(s) != World::kFar)) local.push_back(s);
    }
    require(!any_live.empty(), "spawn cell " + cell_name(w.layout(), cell) + " has no usable entry");
    if (goal && local.empty())
      fail("spawn cell " + cell_name(w.layout(), cell) + ": the goal cannot be reached from it on walkable cells");
    if (local.empty()) local = any_live;  // e.g. a forbidden spawn cell: the character walks off it
    local_pool = SpawnPool(std::move(local));
    pool = &local_pool;
  }
  // A few draws to start away from characters already placed.
  const double r2 = params_.encounter_radius * params_.encounter_radius;
  int state = -1;
  double sx = 0, sy = 0;
  for (int attempt = 0; attempt < 32; ++attempt) {
    state = (*pool)[ch.rng.below(static_cast<std::uint32_t>(pool->size()))];
    const int c = w.state_cell(state);
    const Portal& en = w.patch(c).entries[static_cast<size_t>(state - w.state(c, 0))];
    sx = w.cell_x(c) + en.x;
    sy = w.cell_y(c) + en.y;
    if (starts.clear(sx, sy, r2)) break;
  }
  starts.add(sx, sy);
  return state;
}

void Crowd::commit(int k, Segment s) {
  const World& w = world_of(k);
  Character& ch = chars_[static_cast<size_t>(k)];
  const Move& old = ch.seg.move;
  if (old.cell >= 0) {
    if (ch.entering >= 0) --entering_[static_cast<size_t>(ch.entering)];
    if (old.kind == SegKind::BridgeOut) {
      // Out of the prop: it has room again; a row crossed end to end counts.
      const PropSlot& sl = w.slot(old.slot);
      --slot_inside_[static_cast<size_t>(old.slot)];
      --inside_[static_cast<size_t>(sl.instance)];
      const int parts = static_cast<int>(sl.links.parts.size());
      PropUseStats& ps = stats_.props[static_cast<size_t>(sl.instance)];
      if (parts > 1 && ch.entered_part == 0 && old.part == parts - 1) ++ps.crossings[0];
      if (parts > 1 && ch.entered_part == parts - 1 && old.part == 0) ++ps.crossings[1];
      ch.entered_part = -1;
    }
  }
  avoidance_.place(w, k, s);
  ch.seg = s;
  seg_end_[static_cast<size_t>(k)] = s.start + w.move_frames(s.move);
  ++stats_.segments[static_cast<int>(s.move.kind)];
  ch.entering = -1;
  if (s.move.kind == SegKind::Tile || s.move.kind == SegKind::BridgeOut) {
    const int to = w.destination(s.move);
    if (to >= 0) ch.entering = w.state_cell(to);
  }
  if (ch.entering >= 0) ++entering_[static_cast<size_t>(ch.entering)];
  if (s.move.kind == SegKind::BridgeIn) {
    const int inst = w.slot(s.move.slot).instance;
    ++slot_inside_[static_cast<size_t>(s.move.slot)];
    const int now = ++inside_[static_cast<size_t>(inst)];
    PropUseStats& ps = stats_.props[static_cast<size_t>(inst)];
    ++ps.uses;
    ps.max_inside = std::max(ps.max_inside, now);
    const int cap = w.layout().props[static_cast<size_t>(inst)].capacity;
    if (cap > 0 && now > cap) ++stats_.capacity_exceeded;
    ch.entered_part = s.move.part;
    set_seeking(ch, -1);
    ch.asked[static_cast<size_t>(inst)] = 1;  // used: not again before it has walked away
  } else if (s.move.kind == SegKind::Patch) {
    ++stats_.props[static_cast<size_t>(w.slot(s.move.slot).instance)].patch_connections;
  }
  if (w.goal() >= 0 && s.move.kind == SegKind::Tile && s.move.cell == w.goal() && !ch.reached_goal) {
    ch.reached_goal = true;
    ++stats_.goal_reached;
  }
}

bool Crowd::has_room(int slot) const { return has_room_instance(world_.slot(slot).instance); }

bool Crowd::oncoming(const Move& bridge_in) const {
  // A row is one lane: entering at one end while somebody who came in at
  // another part is still inside would meet them head-on in the middle,
  // past what the avoidance horizon sees when the bridge is chosen.
  if (world_.part_count(bridge_in.slot) <= 1) return false;
  for (std::int32_t o : avoidance_.prop_characters()) {
    const Character& oc = chars_[static_cast<size_t>(o)];
    if (oc.seg.move.slot == bridge_in.slot && oc.entered_part >= 0 && oc.entered_part != bridge_in.part &&
        oc.seg.move.kind != SegKind::BridgeOut)
      return true;
  }
  return false;
}

bool Crowd::has_room_instance(int inst) const {
  const int cap = world_.layout().props[static_cast<size_t>(inst)].capacity;
  return cap == 0 || inside_[static_cast<size_t>(inst)] < cap;
}

bool Crowd::has_room_to_seek(int inst) const {
  const int cap = world_.layout().props[static_cast<size_t>(inst)].capacity;
  return cap == 0 || inside_[static_cast<size_t>(inst)] + seekers_[static_cast<size_t>(inst)] < cap;
}

void Crowd::set_seeking(Character& ch, int inst) {
  if (ch.seeking >= 0) --seekers_[static_cast<size_t>(ch.seeking)];
  ch.seeking = inst;
  if (inst >= 0) ++seekers_[static_cast<size_t>(inst)];
}

struct Crowd::Option {
  std::int64_t cost;
  std::uint64_t key;  // random tie-break
  Move move;
  // pick_option: the distance to the neighbour its check stopped at, a bound
  // from above on its clearance [m].
  double within = 0;
  static bool by_cost(const Option& a, const Option& b) { return a.cost != b.cost ? a.cost < b.cost : a.key < b.key; }
};

struct Crowd::Context {
  const World* w = nullptr;  // the character's world (its style's tiles)
  int state = -1;
  bool prop_state = false, safe = false, goal = false;
  // What kind of place this is decides the preference among its moves.
  PatchKind here = PatchKind::Tile;
  int entry_face = -1;
  double stay_target = -1;  // [frames]
  int seek = -1;            // layout prop the character heads for
};

Crowd::Context Crowd::context(int k, int s) {
  const World& w = world_of(k);
  Character& ch = chars_[static_cast<size_t>(k)];
  Context cx;
  cx.w = &w;
  cx.state = s;
  cx.prop_state = w.is_prop_state(s);
  if (!cx.prop_state) {
    const int c = w.state_cell(s);
    if (!(w.present(c) && w.has_table(c)))
      fail("character " + std::to_string(k) + " reached cell " + cell_name(w.layout(), c) + ", which has no tile");
  }
  cx.safe = w.safe(s);
  cx.goal = params_.behaviour == Behaviour::Goal && w.goal() >= 0 && cx.safe && w.dist_goal(s) != World::kFar;
  if (cx.prop_state && !w.prop_state_is_exit(s)) {
    const PropSlot& sl = w.slot(w.prop_state_slot(s));
    const Patch& pp = lib_->patches[static_cast<size_t>(sl.links.parts[static_cast<size_t>(w.prop_state_part(s))].patch)];
    cx.here = pp.kind;
    cx.entry_face = pp.entries[static_cast<size_t>(w.prop_state_portal(s))].face;
    if (cx.here == PatchKind::Prop && params_.stay_seconds > 0)
      cx.stay_target = params_.stay_seconds * fps() * (0.5 + ch.rng.uniform());
  }
  return cx;
}

int Crowd::decide_seeking(Character& ch, const World& w, int s) {
  // Wandering near a free prop: decide once per approach whether to use it.
  // Give up when somebody was quicker (ask again when it is free) or when
  // avoidance has taken it out of the radius (plus the one connection of slack).
  if (ch.seeking >= 0 && (!has_room_instance(ch.seeking) ||
                          w.prop_distance(ch.seeking, s) > params_.prop_attraction + 1)) {
    ch.asked[static_cast<size_t>(ch.seeking)] = 0;
    set_seeking(ch, -1);
  }
  for (int i = 0; i < w.prop_count(); ++i) {
    const int d = w.prop_distance(i, s);
    if (d > params_.prop_attraction) {
      ch.asked[static_cast<size_t>(i)] = 0;  // out of its radius: may ask again next time
      continue;
    }
    // A full prop, or one enough others are already heading for (inside +
    // heading <= capacity), draws nobody from afar: a crowd would only
    // converge on it and stand round it. Asked again once it has room.
    // Where a bridge in starts (d = 0) a free prop may be taken anyway
    // (nobody has to walk anywhere for that); the one heading for it gives up.
    if (ch.seeking >= 0 || ch.asked[static_cast<size_t>(i)]) continue;
    if (!(has_room_to_seek(i) || (d == 0 && has_room_instance(i)))) continue;
    ch.asked[static_cast<size_t>(i)] = 1;
    if (ch.rng.uniform() < world_.layout().props[static_cast<size_t>(i)].use_probability) set_seeking(ch, i);
  }
  return ch.seeking;
}

void Crowd::gather_options(Character& ch, const Context& cx, std::vector<Option>& options, std::vector<Option>& bridges,
                           bool ignore_props) {
  const World& w = *cx.w;
  const bool safe = cx.safe, goal = cx.goal;
  const int seek = cx.seek;
  w.for_each_move(cx.state, [&](const Move& m, int to) {
    if (to < 0) return;
    if (m.kind == SegKind::BridgeIn) {
      // Offered only into a safe prop entry, from safe ground, when there is room.
      if (!safe || !w.safe(to)) return;
      if (!has_room(m.slot)) {
        // (A layout with props is planned in character order, crowd_plan.cpp:
        // this count is never written from two threads.)
        ++stats_.props[static_cast<size_t>(w.slot(m.slot).instance)].full;
        return;
      }
      bridges.push_back({goal ? w.dist_goal(to) : 0, ch.rng.next(), m});
      return;
    }
    std::int64_t cost;
    if (safe) {
      if (!w.safe(to)) return;
      cost = goal ? w.dist_goal(to) : seek >= 0 ? w.prop_distance(seek, to) : 0;
    } else {
      cost = w.dist_safe(to);
    }
    if (safe && m.kind == SegKind::Patch) {
      if (cx.stay_target >= 0) {
        cost = std::llround(std::abs(w.move_frames(m) - cx.stay_target));
      } else if (cx.here == PatchKind::ExtensibleEnd || cx.here == PatchKind::ExtensibleMiddle) {
        // Rows are crossed: prefer leaving through the face opposite the entry.
        const Patch& pp = lib_->patches[static_cast<size_t>(m.patch)];
        const int exit_face = pp.exits[static_cast<size_t>(pp.connections[static_cast<size_t>(m.conn)].exit)].face;
        cost = cost * 2 + (exit_face == cx.entry_face ? 1 : 0);
      }
    }
    options.push_back({cost, ch.rng.next(), m});
  }, ignore_props);
}

bool Crowd::seek_bridge(int k, const Context& cx, std::vector<Option>& bridges, std::int64_t t, Move& take,
                        const Option*& closest, double& closest_d, DecisionLog& log) const {
  // Take the first that keeps the avoidance radius. If none does, walk on
  // like anybody else (still heading for it); a bridge that comes too close
  // is taken only when every other move comes closer still.
  std::sort(bridges.begin(), bridges.end(), Option::by_cost);
  for (const Option& b : bridges) {
    if (cx.w->slot(b.move.slot).instance != cx.seek) continue;
    if (oncoming(b.move)) continue;
    double d = 0;
    // Against the others' committed motion only: past their segments they
    // choose again and avoid this bridge then (a bridge is long; their
    // straight extrapolation over it turned nearly every seeker away).
    if (params_.avoidance_radius <= 0 || !avoidance_.conflicts(world_, k, b.move, t, &d, true, std::numeric_limits<std::int64_t>::min(),
                                                                       -std::numeric_limits<double>::infinity(), &log.read)) {
      take = b.move;
      return true;
    }
    if (d > closest_d + 1e-9) {
      closest_d = d;
      closest = &b;
    }
  }
  return false;
}

void Crowd::dead_end(int k, const Context& cx, DecisionLog& log) {
  const World& w = *cx.w;
  ++log.dead_ends;
  const int s = cx.state;
  fail("dead end: character " + std::to_string(k) + " at state " + std::to_string(s) +
       (cx.prop_state ? " (in prop '" + w.slot(w.prop_state_slot(s)).inst.name + "')"
                      : " (cell " + cell_name(w.layout(), w.state_cell(s)) + ")") +
       " has no move (library, links or layout tables are inconsistent)");
}

Move Crowd::pick_option(int k, const Context& cx, std::vector<Option>& options, const Option* bridge_pick,
                        double bridge_d, std::int64_t t, DecisionLog& log) {
  std::int64_t best = options[0].cost;
  for (const Option& o : options) best = std::min(best, o.cost);
  const bool ranked = cx.stay_target >= 0;  // stays: nearest duration first, no cut
  const std::int64_t limit =
      ranked      ? std::numeric_limits<std::int64_t>::max()
      : cx.goal   ? best + params_.goal_detour * (cx.here == PatchKind::Tile || cx.here == PatchKind::Prop ? 1 : 2)
      : cx.seek >= 0 ? best + 1  // heading for a prop: one connection of slack to avoid someone
                     : best;
  // Heading for a prop, the moves past the slack stay as a second choice:
  // the radius matters more than the prop (a seeker blocked on every way
  // closer steps aside instead of walking into somebody).
  const bool second_tier = cx.seek >= 0 && params_.avoidance_radius > 0;
  if (second_tier) {
    for (Option& o : options) o.cost = o.cost > limit ? std::numeric_limits<std::int64_t>::max() / 2 + o.cost : o.cost;
  } else {
    options.erase(std::remove_if(options.begin(), options.end(), [&](const Option& o) { return o.cost > limit; }),
                  options.end());
  }
  // The cheapest first (usually free: no sort needed), then the rest in order.
  std::iter_swap(options.begin(), std::min_element(options.begin(), options.end(), Option::by_cost));
  if (params_.avoidance_radius <= 0) return options[0].move;
  // Each check stops at the first neighbour within the radius (give_up
  // infinite), keeping that distance in o.within.
  constexpr double kFirst = std::numeric_limits<double>::infinity();
  auto is_free = [&](Option& o) { return !conflicts(k, o.move, t, &o.within, &log.read, kFirst); };
  if (is_free(options[0])) return options[0].move;
  std::sort(options.begin() + 1, options.end(), Option::by_cost);
  for (size_t i = 1; i < options.size(); ++i)
    if (is_free(options[i])) return options[i].move;
  // Nobody is free: take the one that keeps the most distance. A move that
  // came no farther than the best so far cannot be it: skipped when its first
  // check already saw that close a neighbour, its search cut off when it does.
  ++log.avoidance_failures;
  double best_d = -1;
  Move pick = options[0].move;
  for (const Option& o : options) {
    if (o.within <= best_d + 1e-9) continue;
    double d = 0;
    conflicts(k, o.move, t, &d, &log.read, best_d + 1e-9);
    if (d > best_d + 1e-9) {
      best_d = d;
      pick = o.move;
    }
  }
  if (bridge_pick && bridge_d > best_d + 1e-9) pick = bridge_pick->move;
  return pick;
}

Crowd::Segment Crowd::choose(int k, int s, std::int64_t t, DecisionLog& log) {
  ++log.decisions;
  Character& ch = chars_[static_cast<size_t>(k)];
  Context cx = context(k, s);
  if (!cx.prop_state && cx.safe && !cx.goal && world_.prop_count() > 0) cx.seek = decide_seeking(ch, *cx.w, s);
  std::vector<Option> options, bridges;
  gather_options(ch, cx, options, bridges);
  const Option* bridge_pick = nullptr;
  double bridge_d = -1;
  if (cx.seek >= 0 && !bridges.empty()) {
    Move take;
    if (seek_bridge(k, cx, bridges, t, take, bridge_pick, bridge_d, log)) return {take, t};
  } else if (cx.goal) {
    for (const Option& b : bridges)  // a prop on the way is a route like any other
      if (!oncoming(b.move)) options.push_back(b);
  }
  if (options.empty() && bridge_pick) return {bridge_pick->move, t};
  if (options.empty() && bridges.empty() && !cx.prop_state) {
    // A prop moved onto this cell blocked every way on from here (the
    // character was already in it or committed to it): walk out through it.
    ++log.prop_block_escapes;
    gather_options(ch, cx, options, bridges, true);
    bridges.clear();
  }
  if (options.empty()) dead_end(k, cx, log);
  return {pick_option(k, cx, options, bridge_pick, bridge_d, t, log), t};
}

Crowd::Segment Crowd::choose_counted(int k, int s, std::int64_t t) {
  DecisionLog log;
  try {
    const Segment next = choose(k, s, t, log);
    add_to_stats(log);
    return next;
  } catch (...) {
    add_to_stats(log);  // a dead end counts before it is reported
    throw;
  }
}

void Crowd::add_to_stats(const DecisionLog& log) {
  stats_.decisions += log.decisions;
  stats_.avoidance_failures += log.avoidance_failures;
  stats_.prop_block_escapes += log.prop_block_escapes;
  stats_.dead_ends += log.dead_ends;
}

void Crowd::refresh_pending_empty() {
  bool vacated = false;
  for (int c = 0; c < world_.cell_count() && !vacated; ++c)
    if (world_.effective(c) != world_.requested(c) && !avoidance_.anyone_in(c) &&
        entering_[static_cast<size_t>(c)] == 0)
      vacated = true;
  if (vacated) {
    set_cells_everywhere(world_.layout().cells, occupied());
    avoidance_.refresh_spans(world_);
  }
}

std::vector<std::uint8_t> Crowd::occupied() const {
  std::vector<std::uint8_t> occ(static_cast<size_t>(world_.cell_count()), 0);
  for (int c = 0; c < world_.cell_count(); ++c)
    occ[static_cast<size_t>(c)] = avoidance_.anyone_in(c) || entering_[static_cast<size_t>(c)] > 0;
  // Somebody inside a prop still needs the cells its bridges out lead onto.
  for (int si = 0; si < world_.slot_count(); ++si) {
    if (slot_inside_[static_cast<size_t>(si)] == 0) continue;
    const PropSlot& sl = world_.slot(si);
    for (size_t b = 0; b < sl.links.bridges.size(); ++b) {
      const Bridge& br = sl.links.bridges[b];
      if (br.into_patch) continue;
      occ[static_cast<size_t>(br.cell)] = 1;
      Move m;
      m.kind = SegKind::BridgeOut;
      m.slot = si;
      m.conn = static_cast<std::int32_t>(b);
      const int to = world_.destination(m);
      if (to >= 0) occ[static_cast<size_t>(world_.state_cell(to))] = 1;
    }
  }
  return occ;
}

void Crowd::drop_vacated_slots() {
  for (int si = 0; si < world_.slot_count(); ++si) {
    const PropSlot& sl = world_.slot(si);
    if (sl.retired && !sl.dead && slot_inside_[static_cast<size_t>(si)] == 0) {
      world_.drop_slot(si);
      avoidance_.refresh_spans(world_);
    }
  }
}

void Crowd::move_prop(int i, double x, double y, double yaw) {
  require(i >= 0 && i < world_.prop_count(), "move_prop: prop index " + std::to_string(i) + " out of range (the layout has " +
                                                 std::to_string(world_.prop_count()) + " props)");
  PropInstance inst = world_.layout().props[static_cast<size_t>(i)];
  inst.x = x;
  inst.y = y;
  inst.yaw = yaw;
  validate_prop(*lib_, inst);
  PropLinks links = connect_(*lib_, world_.layout(), inst);
  // Every style's world or none: copies first, the base world last.
  std::vector<World> next = style_worlds_;
  for (World& w : next) w.replace_prop(i, inst, obstacle_links(*lib_, w.layout(), inst, connect_), false);
  const int old = world_.active_slot(i);
  world_.replace_prop(i, inst, std::move(links), slot_inside_[static_cast<size_t>(old)] > 0);
  style_worlds_ = std::move(next);
  slot_inside_.resize(static_cast<size_t>(world_.slot_count()), 0);
  avoidance_.refresh_spans(world_);
  ++stats_.prop_moves;
}

void Crowd::repaint(int i, int j, CellType type, int patch) {
  const Layout& L = world_.layout();
  require(L.inside(i, j), "repaint: cell (" + std::to_string(i) + ", " + std::to_string(j) + ") is outside the " +
                              std::to_string(L.width) + " x " + std::to_string(L.height) + " layout");
  const int c = L.index(i, j);
  std::vector<Cell> cells = L.cells;
  Cell& cell = cells[static_cast<size_t>(c)];
  const auto occ = occupied();
  if (patch >= 0 && patch != cell.patch && world_.present(c))
    require(!occ[static_cast<size_t>(c)], "repaint: cell " + cell_name(L, c) +
                                              " is occupied; its tile cannot change until characters leave it");
  if (patch >= 0) cell.patch = patch;
  if (cell.patch < 0) cell.patch = default_patch_;
  cell.type = type;
  set_cells_everywhere(cells, occ);
  avoidance_.refresh_spans(world_);
  ++stats_.repaints;
}

void Crowd::set_goal(int cell) {
  // Every style's world or none: a world that refuses the goal puts the earlier ones back.
  const int old = world_.goal();
  for (size_t i = 0; i < style_worlds_.size(); ++i) {
    try {
      style_worlds_[i].set_goal(cell);
    } catch (const Error&) {
      for (size_t j = 0; j < i; ++j) style_worlds_[j].set_goal(old);
      throw;
    }
  }
  try {
    world_.set_goal(cell);
  } catch (const Error&) {
    for (World& w : style_worlds_) w.set_goal(old);
    throw;
  }
  avoidance_.refresh_spans(world_);
}

void Crowd::measure_distances(std::int64_t t) {
  // Everybody's ground position once per frame (pairs look them up).
  std::vector<double>& pos = encounters_.positions();
  pos.resize(static_cast<size_t>(characters()) * 2);
  ThreadPool* threads = params_.threads > 1 && characters() >= kThreadedMeasureCharacters ? &pool() : nullptr;
  for_ranges(threads, characters(), threads ? threads->threads() : 1, [&](int, int k0, int k1) {
    for (int k = k0; k < k1; ++k)
      avoidance_.ground_at(k, t, pos[static_cast<size_t>(2 * k)], pos[static_cast<size_t>(2 * k + 1)]);
  });
  encounters_.measure(world_, avoidance_, stats_, threads);
}

}  // namespace mp
