// Crowd construction, spawning and planning (phase 1 of step()).
#include "runtime/crowd.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <thread>

#include "common/error.h"
#include "common/limits.h"

namespace mp {

namespace {
std::string cell_name(const Layout& l, int c) {
  return "(" + std::to_string(c % l.width) + ", " + std::to_string(c / l.width) + ")";
}
}  // namespace

Crowd::Crowd(const Library& lib, const Layout& layout, const CrowdParams& params, PropConnector connect)
    : lib_(&lib),
      params_(params),
      world_(lib, layout, connect),
      connect_(std::move(connect)) {
  require(params.characters >= 1 && params.characters <= limits::kMaxCharacters,
          "characters must be from 1 to " + std::to_string(limits::kMaxCharacters) + ", got " +
              std::to_string(params.characters));
  require(std::isfinite(params.avoidance_radius) && params.avoidance_radius >= 0,
          "avoidance_radius must be >= 0 metres");
  require(std::isfinite(params.blend_halflife) && params.blend_halflife >= 0, "blend_halflife must be >= 0 seconds");
  require(params.avoid_stride >= 1, "avoid_stride must be >= 1");
  require(params.avoid_horizon >= 0, "avoid_horizon must be >= 0 frames");
  require(params.goal_detour >= 0, "goal_detour must be >= 0");
  require(params.threads >= 1, "threads must be >= 1");
  require(std::isfinite(params.stay_seconds) && params.stay_seconds >= 0, "stay_seconds must be >= 0 seconds");
  require(params.prop_attraction >= 0 && params.prop_attraction <= World::kPropReach,
          "prop_attraction must be in [0, " + std::to_string(World::kPropReach) + "] connections");
  if (params_.encounter_radius < 0) params_.encounter_radius = params.avoidance_radius > 0 ? params.avoidance_radius : 0.4;
  const LibraryMotion& mo = lib.motion;
  J_ = mo.skeleton.size();
  require(J_ > 0 && mo.frame_count() > 0 && mo.fps > 0, "library has no motion (no skeleton, frames or frame rate)");
  require(mo.root_offsets.size() == static_cast<size_t>(mo.frame_count()) * 3,
          "library motion: root_offsets size does not match its frames");
  // The runtime indexes samples and frames blindly in its hot loops: check them once.
  for (const Patch& p : lib.patches) {
    if (p.kind != PatchKind::Tile) continue;
    for (const Connection& cn : p.connections)
      if (!(cn.first_sample >= 0 && cn.sample_count >= 0 &&
            static_cast<size_t>(cn.first_sample) + static_cast<size_t>(cn.sample_count) <= p.samples.size()))
        fail("library tile '" + p.name + "': a connection's samples lie outside the tile's sample list");
    for (const RootSample& s : p.samples)
      if (!(s.frame >= 0 && s.frame < mo.frame_count()))
        fail("library tile '" + p.name + "': a root sample plays frame " + std::to_string(s.frame) +
             " but the motion has " + std::to_string(mo.frame_count()) + " frames");
  }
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
  for (int c : params.spawn_cells)
    require(c >= 0 && c < world_.cell_count() && world_.present(c),
            "spawn cell index " + std::to_string(c) + " is outside the layout or empty");
  const int n = world_.cell_count();
  cell_chars_.assign(static_cast<size_t>(n), {});
  entering_.assign(static_cast<size_t>(n), 0);
  inside_.assign(static_cast<size_t>(world_.prop_count()), 0);
  seekers_.assign(static_cast<size_t>(world_.prop_count()), 0);
  slot_inside_.assign(static_cast<size_t>(world_.slot_count()), 0);
  stats_.props.assign(static_cast<size_t>(world_.prop_count()), PropUseStats{});
  setup_ = make_measure_setup(mo, params.measure_params);
  floor_root_ = detect_floor_root(mo, setup_.offsets);
  if (floor_root_.active) floor_root_.heading_offset = heading_corrections(lib);
  if (params.measure) source_ = measure_source(lib, setup_);
  blend_.resize(static_cast<size_t>(params.characters));
  for (auto& b : blend_) {
    b.prev.assign(static_cast<size_t>(J_) * 4, 0);
    b.prev2.assign(static_cast<size_t>(J_) * 4, 0);
    b.off_x.assign(static_cast<size_t>(J_ + 1) * 3, 0);
    b.off_v.assign(static_cast<size_t>(J_ + 1) * 3, 0);
    b.meter = Meter(&setup_);
  }
  spawn();
}

void Crowd::reset_stats() {
  stats_ = CrowdStats{};
  stats_.props.assign(static_cast<size_t>(world_.prop_count()), PropUseStats{});
  close_prev_.clear();
}

void Crowd::world_xy(const Segment& s, std::int64_t t, double& x, double& y) const {
  const SampleSpan sp = world_.span(s.move);
  const std::int64_t i = std::max<std::int64_t>(0, std::min<std::int64_t>(t - s.start, sp.count - 1));
  sp.world(sp.samples[i], x, y);
}

void Crowd::ground_position(int k, double* xy) const {
  world_xy(chars_[static_cast<size_t>(k)].seg, t_, xy[0], xy[1]);
}

void Crowd::spawn() {
  const int N = params_.characters;
  chars_.resize(static_cast<size_t>(N));
  window_.assign(static_cast<size_t>(N), {});
  const bool goal = world_.goal() >= 0 && params_.behaviour == Behaviour::Goal;
  std::vector<std::int32_t> anywhere;  // safe states (that reach the goal)
  for (int c = 0; c < world_.cell_count(); ++c) {
    if (world_.effective(c) != CellType::Walkable) continue;
    for (int e = 0; e < static_cast<int>(world_.patch(c).entries.size()); ++e) {
      const int s = world_.state(c, e);
      if (world_.live(c, e) && world_.safe(s) && (!goal || world_.dist_goal(s) != World::kFar)) anywhere.push_back(s);
    }
  }
  require(!anywhere.empty(), "no entry to spawn at: no walkable route keeps walking (or reaches the goal)");
  std::vector<std::pair<double, double>> starts;
  const double r2 = params_.encounter_radius * params_.encounter_radius;
  for (int k = 0; k < N; ++k) {
    Character& ch = chars_[static_cast<size_t>(k)];
    ch.rng = SplitMix64::stream(params_.seed, static_cast<std::uint64_t>(k));
    ch.asked.assign(static_cast<size_t>(world_.prop_count()), 0);
    std::vector<std::int32_t> local;
    const std::vector<std::int32_t>* pool = &anywhere;
    if (!params_.spawn_cells.empty()) {
      const int c = params_.spawn_cells[static_cast<size_t>(k) % params_.spawn_cells.size()];
      std::vector<std::int32_t> any_live;
      for (int e = 0; e < static_cast<int>(world_.patch(c).entries.size()); ++e) {
        if (!world_.live(c, e)) continue;
        const int s = world_.state(c, e);
        any_live.push_back(s);
        if (world_.safe(s) && (!goal || world_.dist_goal(s) != World::kFar)) local.push_back(s);
      }
      require(!any_live.empty(), "spawn cell " + cell_name(world_.layout(), c) + " has no usable entry");
      if (goal && local.empty())
        fail("spawn cell " + cell_name(world_.layout(), c) + ": the goal cannot be reached from it on walkable cells");
      if (local.empty()) local = any_live;  // e.g. a forbidden spawn cell: the character walks off it
      pool = &local;
    }
    // A few draws to start away from characters already placed.
    int state = -1;
    double sx = 0, sy = 0;
    for (int attempt = 0; attempt < 32; ++attempt) {
      state = (*pool)[ch.rng.below(static_cast<std::uint32_t>(pool->size()))];
      const int c = world_.state_cell(state);
      const Portal& en = world_.patch(c).entries[static_cast<size_t>(state - world_.state(c, 0))];
      sx = world_.cell_x(c) + en.x;
      sy = world_.cell_y(c) + en.y;
      bool clear = true;
      for (const auto& p : starts)
        if ((p.first - sx) * (p.first - sx) + (p.second - sy) * (p.second - sy) < r2) {
          clear = false;
          break;
        }
      if (clear) break;
    }
    starts.emplace_back(sx, sy);
    commit(k, choose(k, state, 0));
  }
  for (int k = 0; k < N; ++k) window_[static_cast<size_t>(k)].push_back(chars_[static_cast<size_t>(k)].seg);
}

void Crowd::commit(int k, Segment s) {
  Character& ch = chars_[static_cast<size_t>(k)];
  const Move& old = ch.seg.move;
  if (old.cell >= 0) {
    auto& list = cell_chars_[static_cast<size_t>(old.cell)];
    list.erase(std::find(list.begin(), list.end(), k));
    if (ch.entering >= 0) --entering_[static_cast<size_t>(ch.entering)];
    if (old.kind == SegKind::BridgeOut) {
      // Out of the prop: it has room again; a row crossed end to end counts.
      const PropSlot& sl = world_.slot(old.slot);
      --slot_inside_[static_cast<size_t>(old.slot)];
      --inside_[static_cast<size_t>(sl.instance)];
      const int parts = static_cast<int>(sl.links.parts.size());
      PropUseStats& ps = stats_.props[static_cast<size_t>(sl.instance)];
      if (parts > 1 && ch.entered_part == 0 && old.part == parts - 1) ++ps.crossings[0];
      if (parts > 1 && ch.entered_part == parts - 1 && old.part == 0) ++ps.crossings[1];
      ch.entered_part = -1;
    }
  }
  const bool was_prop = old.cell >= 0 && old.kind != SegKind::Tile, is_prop = s.move.kind != SegKind::Tile;
  if (was_prop != is_prop) {
    if (is_prop) prop_chars_.insert(std::lower_bound(prop_chars_.begin(), prop_chars_.end(), k), k);
    else prop_chars_.erase(std::lower_bound(prop_chars_.begin(), prop_chars_.end(), k));
  }
  ch.seg = s;
  ch.seg_end = s.start + world_.move_frames(s.move);
  segment_box(s.move, ch.box);
  ++stats_.segments[static_cast<int>(s.move.kind)];
  cell_chars_[static_cast<size_t>(s.move.cell)].push_back(k);
  ch.entering = -1;
  if (s.move.kind == SegKind::Tile || s.move.kind == SegKind::BridgeOut) {
    const int to = world_.destination(s.move);
    if (to >= 0) ch.entering = world_.state_cell(to);
  }
  if (ch.entering >= 0) ++entering_[static_cast<size_t>(ch.entering)];
  if (s.move.kind == SegKind::BridgeIn) {
    const int inst = world_.slot(s.move.slot).instance;
    ++slot_inside_[static_cast<size_t>(s.move.slot)];
    const int now = ++inside_[static_cast<size_t>(inst)];
    PropUseStats& ps = stats_.props[static_cast<size_t>(inst)];
    ++ps.uses;
    ps.max_inside = std::max(ps.max_inside, now);
    const int cap = world_.layout().props[static_cast<size_t>(inst)].capacity;
    if (cap > 0 && now > cap) ++stats_.capacity_exceeded;
    ch.entered_part = s.move.part;
    set_seeking(ch, -1);
    ch.asked[static_cast<size_t>(inst)] = 1;  // used: not again before it has walked away
  } else if (s.move.kind == SegKind::Patch) {
    ++stats_.props[static_cast<size_t>(world_.slot(s.move.slot).instance)].patch_connections;
  }
  if (world_.goal() >= 0 && s.move.kind == SegKind::Tile && s.move.cell == world_.goal() && !ch.reached_goal) {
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
  for (std::int32_t o : prop_chars_) {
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

namespace {

// Ground position of a connection played from `start`, at frame f. Past its
// end it is extrapolated along the last sample velocity: the character is
// committed to keep going through the exit, so that space is as good as reserved.
struct Track {
  SampleSpan sp;
  std::int64_t start;
  // Hot (every avoidance check, every few frames): kept small so it inlines.
  inline void at(std::int64_t f, double& x, double& y) const {
    const std::int64_t i = f - start;
    if (i < sp.count) {
      const RootSample& s = sp.samples[i];
      if (sp.rot == 0.f) {  // tile connections and bridges: a shift only
        x = sp.ox + s.x;
        y = sp.oy + s.y;
      } else {
        sp.world(s, x, y);
      }
      return;
    }
    beyond(i, x, y);
  }
  void beyond(std::int64_t i, double& x, double& y) const {
    const std::int64_t n = sp.count;
    double ax, ay, bx, by;
    sp.world(sp.samples[n - 1], ax, ay);
    sp.world(sp.samples[n >= 2 ? n - 2 : n - 1], bx, by);
    const double k = static_cast<double>(i - n + 1);
    x = ax + (ax - bx) * k;
    y = ay + (ay - by) * k;
  }
};

}  // namespace

void Crowd::segment_box(const Move& m, double* box) const {
  // Every ground point Track::at can return for this move: its samples and
  // the straight extrapolation avoid_horizon frames past its end.
  const SampleSpan sp = world_.span(m);
  box[0] = box[1] = std::numeric_limits<double>::max();
  box[2] = box[3] = std::numeric_limits<double>::lowest();
  auto add = [&](double x, double y) {
    box[0] = std::min(box[0], x);
    box[1] = std::min(box[1], y);
    box[2] = std::max(box[2], x);
    box[3] = std::max(box[3], y);
  };
  double x = 0, y = 0;
  for (std::int32_t i = 0; i < sp.count; ++i) {
    sp.world(sp.samples[i], x, y);
    add(x, y);
  }
  if (sp.count > 0) {
    double px, py;
    sp.world(sp.samples[sp.count >= 2 ? sp.count - 2 : 0], px, py);
    const double h = static_cast<double>(params_.avoid_horizon);
    add(x + (x - px) * h, y + (y - py) * h);
  }
  // float samples placed in double: a hair of slack so the box test never cuts a pair Track would see
  box[0] -= 1e-4;
  box[1] -= 1e-4;
  box[2] += 1e-4;
  box[3] += 1e-4;
}

bool Crowd::conflicts(int k, const Move& m, std::int64_t t, double* min_d) const {
  const double r = params_.avoidance_radius, r2 = r * r;
  const Track mine{world_.span(m), t};
  const std::int64_t n_mine = mine.sp.count;
  const Layout& L = world_.layout();
  const std::int64_t H = params_.avoid_horizon;
  double best = 1e18;
  const int stride = params_.avoid_stride;
  double mb[4];
  segment_box(m, mb);
  // Others are listed in the cell of their segment (a tile connection stays
  // in its cell, its extrapolation spills into the next): look at the cells
  // under this move's box grown by the radius, and one ring more. Bridges
  // and prop patches can reach further than one cell from the cell they are
  // listed in: those (few) characters are checked wherever they are listed.
  const double cs = world_.cell_size();
  auto cell_i = [&](double x) {
    const double f = std::floor((x - L.origin_x) / cs);
    return static_cast<int>(std::max(-1.0, std::min(f, static_cast<double>(L.width))));
  };
  auto cell_j = [&](double y) {
    const double f = std::floor((y - L.origin_y) / cs);
    return static_cast<int>(std::max(-1.0, std::min(f, static_cast<double>(L.height))));
  };
  const int ci = m.cell % L.width, cj = m.cell / L.width;
  const int i0 = std::max(0, std::min(ci, cell_i(mb[0] - r)) - 1), i1 = std::min(L.width - 1, std::max(ci, cell_i(mb[2] + r)) + 1);
  const int j0 = std::max(0, std::min(cj, cell_j(mb[1] - r)) - 1), j1 = std::min(L.height - 1, std::max(cj, cell_j(mb[3] + r)) + 1);
  // true: within the radius (and the caller only wants to know that)
  auto check = [&](std::int32_t o) {
    if (o == k) return false;
    const Character& oc = chars_[static_cast<size_t>(o)];
    if (oc.box[0] > mb[2] + r || oc.box[2] < mb[0] - r || oc.box[1] > mb[3] + r || oc.box[3] < mb[1] - r) return false;
    const Segment& os = oc.seg;
    const Track other{world_.span(os.move), os.start};
    const std::int64_t n_other = other.sp.count;
    // Both committed (plus the extrapolated horizon past either end).
    const std::int64_t lo = std::max(t, os.start);
    const std::int64_t hi = std::min(t + n_mine + H, os.start + n_other + H);
    for (std::int64_t f = lo; f < hi; f += stride) {
      if (f >= t + n_mine && f >= os.start + n_other) break;  // both extrapolated: unknown
      double ax, ay, bx, by;
      mine.at(f, ax, ay);
      other.at(f, bx, by);
      const double d2 = (ax - bx) * (ax - bx) + (ay - by) * (ay - by);
      if (d2 < best) {
        best = d2;
        if (d2 < r2 && !min_d) return true;
      }
    }
    return false;
  };
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i)
      for (std::int32_t o : cell_chars_[static_cast<size_t>(L.index(i, j))])
        if (check(o)) return true;
  for (std::int32_t o : prop_chars_) {
    const int oc = chars_[static_cast<size_t>(o)].seg.move.cell;
    const int oi = oc % L.width, oj = oc / L.width;
    if (oi >= i0 && oi <= i1 && oj >= j0 && oj <= j1) continue;  // seen above
    if (check(o)) return true;
  }
  if (min_d) *min_d = std::sqrt(best);
  return best < r2;
}

Crowd::Segment Crowd::choose(int k, int s, std::int64_t t) {
  ++stats_.decisions;
  Character& ch = chars_[static_cast<size_t>(k)];
  const bool prop_state = world_.is_prop_state(s);
  if (!prop_state) {
    const int c = world_.state_cell(s);
    if (!(world_.present(c) && world_.has_table(c)))
      fail("character " + std::to_string(k) + " reached cell " + cell_name(world_.layout(), c) + ", which has no tile");
  }
  const bool safe = world_.safe(s);
  const bool goal = params_.behaviour == Behaviour::Goal && world_.goal() >= 0 && safe &&
                    world_.dist_goal(s) != World::kFar;
  struct Option {
    std::int64_t cost;
    std::uint64_t key;
    Move move;
  };
  std::vector<Option> options, bridges;
  // What kind of place this is decides the preference among its moves.
  PatchKind here = PatchKind::Tile;
  int entry_face = -1;
  double stay_target = -1;  // [frames]
  if (prop_state && !world_.prop_state_is_exit(s)) {
    const PropSlot& sl = world_.slot(world_.prop_state_slot(s));
    const Patch& pp = lib_->patches[static_cast<size_t>(sl.links.parts[static_cast<size_t>(world_.prop_state_part(s))].patch)];
    here = pp.kind;
    entry_face = pp.entries[static_cast<size_t>(world_.prop_state_portal(s))].face;
    if (here == PatchKind::Prop && params_.stay_seconds > 0)
      stay_target = params_.stay_seconds * fps() * (0.5 + ch.rng.uniform());
  }
  // Wandering near a free prop: decide once per approach whether to use it.
  int seek = -1;
  if (!prop_state && safe && !goal && world_.prop_count() > 0) {
    // Give up when somebody was quicker (ask again when it is free) or when
    // avoidance has taken it out of the radius (plus the one connection of slack).
    if (ch.seeking >= 0 && (!has_room_instance(ch.seeking) ||
                            world_.prop_distance(ch.seeking, s) > params_.prop_attraction + 1)) {
      ch.asked[static_cast<size_t>(ch.seeking)] = 0;
      set_seeking(ch, -1);
    }
    for (int i = 0; i < world_.prop_count(); ++i) {
      const int d = world_.prop_distance(i, s);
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
    seek = ch.seeking;
  }
  world_.for_each_move(s, [&](const Move& m, int to) {
    if (to < 0) return;
    if (m.kind == SegKind::BridgeIn) {
      // Offered only into a safe prop entry, from safe ground, when there is room.
      if (!safe || !world_.safe(to)) return;
      if (!has_room(m.slot)) {
        ++stats_.props[static_cast<size_t>(world_.slot(m.slot).instance)].full;
        return;
      }
      bridges.push_back({goal ? world_.dist_goal(to) : 0, ch.rng.next(), m});
      return;
    }
    std::int64_t cost;
    if (safe) {
      if (!world_.safe(to)) return;
      cost = goal ? world_.dist_goal(to) : seek >= 0 ? world_.prop_distance(seek, to) : 0;
    } else {
      cost = world_.dist_safe(to);
    }
    if (safe && m.kind == SegKind::Patch) {
      if (stay_target >= 0) {
        cost = std::llround(std::abs(world_.move_frames(m) - stay_target));
      } else if (here == PatchKind::ExtensibleEnd || here == PatchKind::ExtensibleMiddle) {
        // Rows are crossed: prefer leaving through the face opposite the entry.
        const Patch& pp = lib_->patches[static_cast<size_t>(m.patch)];
        const int exit_face = pp.exits[static_cast<size_t>(pp.connections[static_cast<size_t>(m.conn)].exit)].face;
        cost = cost * 2 + (exit_face == entry_face ? 1 : 0);
      }
    }
    options.push_back({cost, ch.rng.next(), m});
  });
  auto by_cost = [](const Option& a, const Option& b) { return a.cost != b.cost ? a.cost < b.cost : a.key < b.key; };
  // Heading for a prop and at one of its bridges: take the first that keeps
  // the avoidance radius. If none does, walk on like anybody else (the
  // options below, still heading for it); a bridge that comes too close is
  // taken only when every other move comes closer still.
  const Option* bridge_pick = nullptr;
  double bridge_d = -1;
  if (seek >= 0 && !bridges.empty()) {
    std::sort(bridges.begin(), bridges.end(), by_cost);
    for (const Option& b : bridges) {
      if (world_.slot(b.move.slot).instance != seek) continue;
      if (oncoming(b.move)) continue;
      if (params_.avoidance_radius <= 0) return {b.move, t};
      double d = 0;
      if (!conflicts(k, b.move, t, &d)) return {b.move, t};
      if (d > bridge_d + 1e-9) {
        bridge_d = d;
        bridge_pick = &b;
      }
    }
  } else if (goal) {
    for (const Option& b : bridges)  // a prop on the way is a route like any other
      if (!oncoming(b.move)) options.push_back(b);
  }
  if (options.empty() && bridge_pick) return {bridge_pick->move, t};
  if (options.empty()) {
    ++stats_.dead_ends;
    fail("dead end: character " + std::to_string(k) + " at state " + std::to_string(s) +
         (prop_state ? " (in prop '" + world_.slot(world_.prop_state_slot(s)).inst.name + "')"
                     : " (cell " + cell_name(world_.layout(), world_.state_cell(s)) + ")") +
         " has no move (library, links or layout tables are inconsistent)");
  }
  std::int64_t best = options[0].cost;
  for (const Option& o : options) best = std::min(best, o.cost);
  const bool ranked = stay_target >= 0;  // stays: nearest duration first, no cut
  const std::int64_t limit = ranked ? std::numeric_limits<std::int64_t>::max()
                             : goal  ? best + params_.goal_detour * (here == PatchKind::Tile || here == PatchKind::Prop ? 1 : 2)
                             : seek >= 0 ? best + 1  // heading for a prop: one connection of slack to avoid someone
                                     : best;
  // Heading for a prop, the moves past the slack stay as a second choice:
  // the radius matters more than the prop (a seeker blocked on every way
  // closer steps aside instead of walking into somebody).
  const bool second_tier = seek >= 0 && params_.avoidance_radius > 0;
  if (second_tier) {
    for (Option& o : options) o.cost = o.cost > limit ? std::numeric_limits<std::int64_t>::max() / 2 + o.cost : o.cost;
  } else {
    options.erase(std::remove_if(options.begin(), options.end(), [&](const Option& o) { return o.cost > limit; }),
                  options.end());
  }
  std::sort(options.begin(), options.end(), by_cost);
  if (params_.avoidance_radius > 0) {
    for (const Option& o : options)
      if (!conflicts(k, o.move, t, nullptr)) return {o.move, t};
    // Nobody is free: take the one that keeps the most distance.
    ++stats_.avoidance_failures;
    double best_d = -1;
    Move pick = options[0].move;
    for (const Option& o : options) {
      double d = 0;
      conflicts(k, o.move, t, &d);
      if (d > best_d + 1e-9) {
        best_d = d;
        pick = o.move;
      }
    }
    if (bridge_pick && bridge_d > best_d + 1e-9) pick = bridge_pick->move;
    return {pick, t};
  }
  return {options[0].move, t};
}

void Crowd::refresh_pending_empty() {
  bool vacated = false;
  for (int c = 0; c < world_.cell_count() && !vacated; ++c)
    if (world_.effective(c) != world_.requested(c) && cell_chars_[static_cast<size_t>(c)].empty() &&
        entering_[static_cast<size_t>(c)] == 0)
      vacated = true;
  if (vacated) world_.set_cells(world_.layout().cells, occupied());
}

std::vector<std::uint8_t> Crowd::occupied() const {
  std::vector<std::uint8_t> occ(static_cast<size_t>(world_.cell_count()), 0);
  for (int c = 0; c < world_.cell_count(); ++c)
    occ[static_cast<size_t>(c)] = !cell_chars_[static_cast<size_t>(c)].empty() || entering_[static_cast<size_t>(c)] > 0;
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
    if (sl.retired && !sl.dead && slot_inside_[static_cast<size_t>(si)] == 0) world_.drop_slot(si);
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
  const int old = world_.active_slot(i);
  world_.replace_prop(i, inst, std::move(links), slot_inside_[static_cast<size_t>(old)] > 0);
  slot_inside_.resize(static_cast<size_t>(world_.slot_count()), 0);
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
  world_.set_cells(cells, occ);
  ++stats_.repaints;
}

void Crowd::set_goal(int cell) { world_.set_goal(cell); }

void Crowd::measure_distances(std::int64_t t) {
  const Layout& L = world_.layout();
  const double r2 = params_.encounter_radius * params_.encounter_radius;
  close_now_.clear();
  double best = stats_.min_distance * stats_.min_distance;
  static const int fwd[4][2] = {{1, 0}, {-1, 1}, {0, 1}, {1, 1}};
  // Everybody's ground position once per frame (pairs look them up).
  pos_now_.resize(static_cast<size_t>(characters()) * 2);
  for (int k = 0; k < characters(); ++k)
    world_xy(chars_[static_cast<size_t>(k)].seg, t, pos_now_[static_cast<size_t>(2 * k)], pos_now_[static_cast<size_t>(2 * k + 1)]);
  auto pos = [&](int k, double& x, double& y) {
    x = pos_now_[static_cast<size_t>(2 * k)];
    y = pos_now_[static_cast<size_t>(2 * k + 1)];
  };
  auto pair = [&](int a, int b) {
    double ax, ay, bx, by;
    pos(a, ax, ay);
    pos(b, bx, by);
    const double d2 = (ax - bx) * (ax - bx) + (ay - by) * (ay - by);
    if (d2 < best) best = d2;
    if (d2 < r2) {
      ++stats_.close_pair_frames;
      close_now_.push_back(static_cast<std::uint64_t>(std::min(a, b)) << 32 | static_cast<std::uint32_t>(std::max(a, b)));
    }
  };
  // Pairs are found by where characters stand, not by the cell their
  // segment is listed in (a bridge or a prop patch reaches past that cell):
  // characters bucketed by the cell under them (clamped onto the grid), each
  // cell against itself and its forward neighbours. Exact for radii up to
  // the cell size. Buckets list characters in index order (counting sort).
  const int n = world_.cell_count();
  bucket_begin_.assign(static_cast<size_t>(n) + 1, 0);
  bucket_.resize(static_cast<size_t>(characters()));
  auto cell_of = [&](int k) {
    const double fi = std::floor((pos_now_[static_cast<size_t>(2 * k)] - L.origin_x) / world_.cell_size());
    const double fj = std::floor((pos_now_[static_cast<size_t>(2 * k + 1)] - L.origin_y) / world_.cell_size());
    const int i = static_cast<int>(std::max(0.0, std::min(fi, L.width - 1.0)));
    const int j = static_cast<int>(std::max(0.0, std::min(fj, L.height - 1.0)));
    return L.index(i, j);
  };
  for (int k = 0; k < characters(); ++k) ++bucket_begin_[static_cast<size_t>(cell_of(k)) + 1];
  for (int c = 0; c < n; ++c) bucket_begin_[static_cast<size_t>(c) + 1] += bucket_begin_[static_cast<size_t>(c)];
  {
    std::vector<std::int32_t> fill(bucket_begin_.begin(), bucket_begin_.end() - 1);
    for (int k = 0; k < characters(); ++k) bucket_[static_cast<size_t>(fill[static_cast<size_t>(cell_of(k))]++)] = k;
  }
  for (int c = 0; c < n; ++c) {
    const auto& segs = cell_chars_[static_cast<size_t>(c)];
    if (!segs.empty() && world_.effective(c) == CellType::Forbidden)
      stats_.forbidden_character_frames += static_cast<std::int64_t>(segs.size());
    const std::int32_t b0 = bucket_begin_[static_cast<size_t>(c)], b1 = bucket_begin_[static_cast<size_t>(c) + 1];
    if (b0 == b1) continue;
    for (std::int32_t a = b0; a < b1; ++a)
      for (std::int32_t b = a + 1; b < b1; ++b) pair(bucket_[static_cast<size_t>(a)], bucket_[static_cast<size_t>(b)]);
    const int ci = c % L.width, cj = c / L.width;
    for (const auto& d : fwd) {
      if (!L.inside(ci + d[0], cj + d[1])) continue;
      const int c2 = L.index(ci + d[0], cj + d[1]);
      for (std::int32_t q = bucket_begin_[static_cast<size_t>(c2)]; q < bucket_begin_[static_cast<size_t>(c2) + 1]; ++q)
        for (std::int32_t a = b0; a < b1; ++a) pair(bucket_[static_cast<size_t>(a)], bucket_[static_cast<size_t>(q)]);
    }
  }
  stats_.min_distance = std::sqrt(best);
  std::sort(close_now_.begin(), close_now_.end());
  size_t ip = 0;
  for (std::uint64_t key : close_now_) {
    while (ip < close_prev_.size() && close_prev_[ip] < key) ++ip;
    if (ip >= close_prev_.size() || close_prev_[ip] != key) ++stats_.close_encounters;
  }
  std::swap(close_prev_, close_now_);
}

void Crowd::plan_frame(std::int64_t t) {
  if (world_.has_pending_empty()) refresh_pending_empty();
  drop_vacated_slots();
  for (int k = 0; k < characters(); ++k) {
    Character& ch = chars_[static_cast<size_t>(k)];
    if (t < ch.seg_end) continue;
    const int s2 = world_.destination(ch.seg.move);
    if (s2 < 0)
      fail("character " + std::to_string(k) + ": its " + seg_kind_name(ch.seg.move.kind) + " segment leads nowhere");
    const Segment next = choose(k, s2, t);
    if (!world_.is_prop_state(s2) && world_.effective(world_.state_cell(s2)) == CellType::Walkable &&
        next.move.kind == SegKind::Tile) {
      const int c3 = world_.next_cell(next.move.cell, next.move.conn);
      if (c3 >= 0 && world_.effective(c3) == CellType::Forbidden) ++stats_.forbidden_entries;
    }
    commit(k, next);
    window_[static_cast<size_t>(k)].push_back(next);
  }
  measure_distances(t);
}

void Crowd::step(int frames, float* rotations, float* root_positions) {
  require(frames >= 0, "step: frames must be >= 0");
  const auto t_begin = std::chrono::steady_clock::now();
  const std::int64_t t0 = t_;
  for (int k = 0; k < characters(); ++k) {
    auto& w = window_[static_cast<size_t>(k)];
    w.clear();
    w.push_back(chars_[static_cast<size_t>(k)].seg);
  }
  for (int f = 0; f < frames; ++f) plan_frame(t0 + f);
  const auto t_planned = std::chrono::steady_clock::now();
  const bool synth = rotations || root_positions || params_.measure;
  if (synth) {
    const int T = std::min(params_.threads, characters());
    std::vector<MotionStats> part(static_cast<size_t>(T)), part_props(static_cast<size_t>(T));
    std::vector<std::int64_t> jumps(static_cast<size_t>(T), 0);
    auto run = [&](int w) {
      const int k0 = characters() * w / T, k1 = characters() * (w + 1) / T;
      synthesize(k0, k1, t0, frames, rotations, root_positions, part[static_cast<size_t>(w)],
                 part_props[static_cast<size_t>(w)], &jumps[static_cast<size_t>(w)]);
    };
    if (T == 1) {
      run(0);
    } else {
      std::vector<std::thread> pool;
      for (int w = 1; w < T; ++w) pool.emplace_back(run, w);
      run(0);
      for (auto& th : pool) th.join();
    }
    for (int w = 0; w < T; ++w) {
      stats_.output.merge(part[static_cast<size_t>(w)]);
      stats_.output_props.merge(part_props[static_cast<size_t>(w)]);
      stats_.jumps += jumps[static_cast<size_t>(w)];
    }
  } else {
    for (auto& b : blend_) {
      b.out_count = 0;
      b.active = false;
      b.prev_frame = -2;
      b.meter.reset();
    }
  }
  for (int k = 0; k < characters(); ++k) {
    const auto& w = window_[static_cast<size_t>(k)];
    for (const Segment& s : w)
      if (s.start >= t0 && s.start < t0 + frames) ++stats_.junctions;
  }
  t_ = t0 + frames;
  const auto t_end = std::chrono::steady_clock::now();
  stats_.frames += frames;
  stats_.character_frames += static_cast<std::int64_t>(frames) * characters();
  stats_.planning_seconds += std::chrono::duration<double>(t_planned - t_begin).count();
  stats_.synthesis_seconds += std::chrono::duration<double>(t_end - t_planned).count();
  stats_.seconds += std::chrono::duration<double>(t_end - t_begin).count();
}

}  // namespace mp
