#include "tiles/transition_tile.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <unordered_map>

#include "common/error.h"
#include "tiles/json_text.h"

namespace mp {

namespace {

constexpr double kPi = 3.14159265358979323846;
const char* const kSideNames[4] = {"south", "east", "north", "west"};

double wrap_angle(double a) {
  a = std::fmod(a + kPi, 2 * kPi);
  if (a < 0) a += 2 * kPi;
  return a - kPi;
}

// How far into the tile a point is, seen from side s (the travel coordinate
// of a straight path that entered across s).
double depth(Side s, double size, const RootSample& r) {
  switch (s) {
    case Side::South: return r.y;
    case Side::East: return size - r.x;
    case Side::North: return size - r.y;
    default: return r.x;
  }
}

int straight_mask(Side in) { return (1 << static_cast<int>(in)) | (1 << static_cast<int>(opposite(in))); }

const Patch& tile_named(const Library& lib, const std::string& name) {
  std::string names;
  for (const Patch& p : lib.patches) {
    if (p.kind != PatchKind::Tile) continue;
    if (p.name == name) return p;
    names += (names.empty() ? "'" : ", '") + p.name + "'";
  }
  throw Error("build-transition: the library has no tile named '" + name + "' (its tiles: " +
              (names.empty() ? std::string("none") : names) + "); add it first with build-tile MOCAP... --name " +
              name + " --out LIB");
}

// Connections of `t` that enter across `in` and leave across the opposite
// side, valid in a straight cell (the segments a transition starts or ends with).
std::vector<int> straight_connections(const Patch& t, Side in) {
  const int m = straight_mask(in);
  std::vector<int> out;
  for (int k = 0; k < static_cast<int>(t.connections.size()); ++k) {
    const Connection& c = t.connections[static_cast<size_t>(k)];
    if (c.sample_count < 2 || !((c.valid_masks >> m) & 1)) continue;
    if (t.entries[static_cast<size_t>(c.entry)].side == in && t.exits[static_cast<size_t>(c.exit)].side == opposite(in))
      out.push_back(k);
  }
  return out;
}

// Mean over joints of 1 - |q_f . q_g| for library frames f and g (0 same
// pose; ~angle^2 / 8 for small joint angles).
double pose_distance(const LibraryMotion& m, int f, int g) {
  const size_t joints = static_cast<size_t>(m.skeleton.size());
  const float* a = &m.rotations[static_cast<size_t>(f) * joints * 4];
  const float* b = &m.rotations[static_cast<size_t>(g) * joints * 4];
  double sum = 0;
  for (size_t j = 0; j < joints; ++j) {
    const double d = std::fabs(a[4 * j] * b[4 * j] + a[4 * j + 1] * b[4 * j + 1] + a[4 * j + 2] * b[4 * j + 2] +
                               a[4 * j + 3] * b[4 * j + 3]);
    sum += 1.0 - std::min(1.0, d);  // monotonic in the joint's angle, without acos per joint
  }
  return joints ? sum / static_cast<double>(joints) : 0.0;
}

// Where one connection hands over to the other: samples [0, i) of the
// first, edited, then samples [j, end) of the second.
struct Switch {
  int i = -1, j = -1;
  double dx = 0, dy = 0, dyaw = 0;  // offset of the second segment's sample j from the first's sample i
  double pose = 0;                  // pose distance over the frames around the switch (pose_distance)
  double cost = std::numeric_limits<double>::infinity();
};

struct Segments {
  const RootSample* a;
  int na;
  const RootSample* b;
  int nb;
};

// Pose distance of the two segments around (i, j), frames i-h..i+h against
// j-h..j+h: a window, so a switch also matches the direction the limbs move
// in (the gait phase), not only one pose.
double window_distance(const LibraryMotion& m, const Segments& s, int i, int j, int h) {
  double sum = 0;
  int n = 0;
  for (int t = -h; t <= h; ++t) {
    if (i + t < 0 || i + t >= s.na || j + t < 0 || j + t >= s.nb) continue;
    sum += pose_distance(m, s.a[i + t].frame, s.b[j + t].frame);
    ++n;
  }
  return sum / n;
}

// Whether the first segment, edited over its last `blend` samples before i,
// stays inside the tile.
bool blend_inside(const Segments& s, const Switch& w, int blend, double size, double tol) {
  const int from = w.i - blend;
  for (int k = std::max(0, from); k < w.i; ++k) {
    const double f = static_cast<double>(k - from) / blend;
    const double x = s.a[k].x + f * w.dx, y = s.a[k].y + f * w.dy;
    if (x < -tol || y < -tol || x > size + tol || y > size + tol) return false;
  }
  return true;
}

struct BlendRules {
  Side in;
  double size;
  int blend;  // samples
  int half_window;  // frames each side of a switch that window_distance compares
  const TransitionParams* p;
};

// Across the direction of travel (any fixed orientation per side).
double lateral(Side s, double size, const RootSample& r) {
  switch (s) {
    case Side::South: return r.x;
    case Side::East: return r.y;
    case Side::North: return size - r.x;
    default: return size - r.y;
  }
}

// The second tile's straight segments' samples inside the switch window,
// binned by (depth, lateral) in cells of the largest switch offset, so a
// sample of the first segment meets only the samples it could switch to.
class SwitchIndex {
 public:
  SwitchIndex(const Patch& second, const std::vector<int>& conns, const BlendRules& r)
      : cell_(std::max(r.p->max_position_edit, 0.02)) {
    for (int kb : conns) {
      const Connection& cb = second.connections[static_cast<size_t>(kb)];
      for (int j = 0; j < cb.sample_count; ++j) {
        const RootSample& s = second.samples[static_cast<size_t>(cb.first_sample + j)];
        const double u = depth(r.in, r.size, s);
        if (u < r.p->switch_begin * r.size - cell_ || u > r.p->switch_end * r.size + cell_) continue;
        bins_[key(bin(u), bin(lateral(r.in, r.size, s)))].push_back({kb, j});
      }
    }
  }
  struct Ref {
    int conn, sample;
  };
  template <typename F>
  void near(double u, double l, F&& f) const {
    for (int du = -1; du <= 1; ++du)
      for (int dl = -1; dl <= 1; ++dl) {
        auto it = bins_.find(key(bin(u) + du, bin(l) + dl));
        if (it == bins_.end()) continue;
        for (const Ref& ref : it->second) f(ref);
      }
  }

 private:
  long long bin(double v) const { return static_cast<long long>(std::floor(v / cell_)); }
  static long long key(long long a, long long b) { return a * 1000003LL + b; }
  double cell_;
  std::unordered_map<long long, std::vector<Ref>> bins_;
};

// One connection made: entry `entry` of the first tile, exit `exit` of the second.
struct Made {
  int entry = -1, exit = -1, ca = -1, cb = -1;
  Switch s;
};

// Per exit of the second tile, the cheapest switch from first-tile
// connection ka into a second-tile segment ending there: pose distance
// first, the blended offset breaking ties.
void switches_from(const Library& lib, const Patch& first, int ka, const Patch& second, const SwitchIndex& index,
                   const BlendRules& r, std::map<int, Made>& per_exit) {
  const Connection& ca = first.connections[static_cast<size_t>(ka)];
  const RootSample* a = &first.samples[static_cast<size_t>(ca.first_sample)];
  for (int i = 1; i < ca.sample_count; ++i) {
    const double u = depth(r.in, r.size, a[i]);
    if (u < r.p->switch_begin * r.size || u > r.p->switch_end * r.size) continue;
    index.near(u, lateral(r.in, r.size, a[i]), [&](const SwitchIndex::Ref& ref) {
      const Connection& cb = second.connections[static_cast<size_t>(ref.conn)];
      const RootSample& b = second.samples[static_cast<size_t>(cb.first_sample + ref.sample)];
      Switch w;
      w.i = i;
      w.j = ref.sample;
      w.dx = b.x - a[i].x;
      w.dy = b.y - a[i].y;
      w.dyaw = wrap_angle(b.yaw - a[i].yaw);
      const double offset = std::hypot(w.dx, w.dy);
      if (offset > r.p->max_position_edit || std::fabs(w.dyaw) > r.p->max_heading_edit) return;
      const double edit = offset / std::max(r.p->max_position_edit, 1e-6) +
                          std::fabs(w.dyaw) / std::max(r.p->max_heading_edit, 1e-6);
      Made& slot = per_exit[cb.exit];
      const double floor_cost = 0.05 * edit;
      if (slot.s.i >= 0 && floor_cost >= slot.s.cost) return;
      const Segments s{a, ca.sample_count, &second.samples[static_cast<size_t>(cb.first_sample)], cb.sample_count};
      // The centre pair alone is one of the window's 2h + 1 pairs: skip the rest when it cannot win.
      const int pairs = 2 * r.half_window + 1;
      if (slot.s.i >= 0 && pose_distance(lib.motion, a[i].frame, s.b[w.j].frame) / pairs + floor_cost >= slot.s.cost)
        return;
      w.pose = window_distance(lib.motion, s, i, w.j, r.half_window);
      w.cost = w.pose + floor_cost;
      if ((slot.s.i < 0 || w.cost < slot.s.cost) && blend_inside(s, w, std::min(r.blend, i), r.size, r.p->inside_tolerance))
        slot = Made{ca.entry, cb.exit, ka, ref.conn, w};
    });
  }
}

struct DirectionStats {
  int entries_available = 0;  // entries of the first tile on the entry side
  int connections = 0;
  double pose_sum = 0, pose_max = 0, offset_sum = 0;
};

// Connections grouped per entry (by_entry) or per exit, the `keep` least edited of each.
std::map<int, std::vector<int>> least_edited(const Patch& first, const std::vector<int>& conns, size_t keep, bool by_entry_side) {
  std::map<int, std::vector<int>> by_entry;
  for (int k : conns) {
    const Connection& c = first.connections[static_cast<size_t>(k)];
    by_entry[by_entry_side ? c.entry : c.exit].push_back(k);
  }
  auto edit = [&](int k) {
    const Connection& c = first.connections[static_cast<size_t>(k)];
    return std::hypot(c.edit_dx, c.edit_dy) + std::fabs(c.edit_dyaw) + 0.1 * c.jumps;
  };
  for (auto& kv : by_entry) {
    std::sort(kv.second.begin(), kv.second.end(), [&](int x, int y) { return edit(x) < edit(y); });
    if (kv.second.size() > keep) kv.second.resize(keep);
  }
  return by_entry;
}

// Every connection from `first` entering across `in` into `second` leaving
// across the opposite side: per entry the cheapest switch into each exit,
// the `max_connections_per_entry` cheapest exits kept.
std::vector<Made> connect_direction(const Library& lib, const Patch& first, const Patch& second, Side in,
                                    const BlendRules& r, DirectionStats& stats) {
  std::vector<int> ends;  // per exit of the second tile, its 2 least edited straight segments
  for (const auto& kv : least_edited(second, straight_connections(second, in), 2, false))
    ends.insert(ends.end(), kv.second.begin(), kv.second.end());
  const SwitchIndex index(second, ends, r);
  for (const Portal& e : first.entries) stats.entries_available += e.side == in ? 1 : 0;
  std::vector<Made> out;
  for (const auto& [entry, list] : least_edited(first, straight_connections(first, in), 2, true)) {
    std::map<int, Made> per_exit;
    for (int ka : list) switches_from(lib, first, ka, second, index, r, per_exit);
    std::vector<Made> mine;
    for (const auto& kv : per_exit)
      if (kv.second.s.i >= 0) mine.push_back(kv.second);
    std::sort(mine.begin(), mine.end(), [](const Made& x, const Made& y) { return x.s.cost < y.s.cost; });
    if (static_cast<int>(mine.size()) > r.p->max_connections_per_entry)
      mine.resize(static_cast<size_t>(r.p->max_connections_per_entry));
    for (const Made& x : mine) {
      stats.pose_sum += x.s.pose;
      stats.pose_max = std::max(stats.pose_max, x.s.pose);
      stats.offset_sum += std::hypot(x.s.dx, x.s.dy);
    }
    out.insert(out.end(), mine.begin(), mine.end());
  }
  stats.connections = static_cast<int>(out.size());
  return out;
}

// Index of `source` portal in `list` (copied on first use, partner -1: the
// runtime finds the neighbour's entry by position, heading and pose).
int copy_portal(std::map<int, int>& index, std::vector<Portal>& list, const Portal& source, int source_index) {
  auto it = index.find(source_index);
  if (it != index.end()) return it->second;
  Portal q = source;
  q.partner = -1;
  list.push_back(q);
  const int at = static_cast<int>(list.size()) - 1;
  index[source_index] = at;
  return at;
}

// Appends one direction's connections and their samples to `t`.
void add_direction(Patch& t, const Patch& first, const Patch& second, const std::vector<Made>& made, int blend) {
  std::map<int, int> entry_index, exit_index;
  std::uint16_t valid = 0;
  for (int m = 1; m < 16; ++m)
    if ((m & t.open_sides) == t.open_sides) valid = static_cast<std::uint16_t>(valid | (1u << m));
  for (const Made& x : made) {
    Connection c;
    c.entry = copy_portal(entry_index, t.entries, first.entries[static_cast<size_t>(x.entry)], x.entry);
    c.exit = copy_portal(exit_index, t.exits, second.exits[static_cast<size_t>(x.exit)], x.exit);
    const Connection& ca = first.connections[static_cast<size_t>(x.ca)];
    const Connection& cb = second.connections[static_cast<size_t>(x.cb)];
    c.first_sample = static_cast<std::int32_t>(t.samples.size());
    const int b = std::min(blend, x.s.i), from = x.s.i - b;
    for (int k = 0; k < x.s.i; ++k) {
      RootSample r = first.samples[static_cast<size_t>(ca.first_sample + k)];
      const double f = k < from ? 0.0 : static_cast<double>(k - from) / b;
      r.x = static_cast<float>(r.x + f * x.s.dx);
      r.y = static_cast<float>(r.y + f * x.s.dy);
      r.yaw = static_cast<float>(wrap_angle(r.yaw + f * x.s.dyaw));
      t.samples.push_back(r);
    }
    for (int k = x.s.j; k < cb.sample_count; ++k) t.samples.push_back(second.samples[static_cast<size_t>(cb.first_sample + k)]);
    c.sample_count = static_cast<std::int32_t>(t.samples.size()) - c.first_sample;
    c.jumps = ca.jumps + cb.jumps + 1;
    c.edit_dx = static_cast<float>(x.s.dx);
    c.edit_dy = static_cast<float>(x.s.dy);
    c.edit_dyaw = static_cast<float>(x.s.dyaw);
    c.valid_masks = valid;
    t.connections.push_back(c);
  }
}

JsonObject direction_report(const DirectionStats& s, int entries_kept) {
  JsonObject j;
  j.add("entries_available", s.entries_available).add("entries_kept", entries_kept).add("connections", s.connections);
  if (s.connections > 0)
    j.add("switch_pose_distance_mean", s.pose_sum / s.connections).add("switch_pose_distance_max", s.pose_max)
        .add("switch_offset_mean_m", s.offset_sum / s.connections);
  return j;
}

int distinct_entries(const std::vector<Made>& made) {
  std::vector<int> e;
  for (const Made& m : made) e.push_back(m.entry);
  std::sort(e.begin(), e.end());
  return static_cast<int>(std::unique(e.begin(), e.end()) - e.begin());
}

std::string no_connection(const Patch& first, const Patch& second, Side in, const TransitionParams& p) {
  return "build-transition: no straight '" + first.name + "' segment entering from the " +
         kSideNames[static_cast<int>(in)] + " switches into a straight '" + second.name +
         "' segment within " + JsonObject::number(p.max_position_edit) + " m and " +
         JsonObject::number(p.max_heading_edit) + " rad between " + JsonObject::number(p.switch_begin) + " and " +
         JsonObject::number(p.switch_end) +
         " of the way across; both tiles need straight connections that way (check LIB), or raise "
         "max_position_edit / max_heading_edit";
}

// Frames each side of a switch in the phase window: phase_window seconds
// across, centred (1/15 s at 30 fps: one frame each side, three in all).
int phase_half_window(const TransitionParams& p, double fps) {
  return static_cast<int>(std::lround(0.5 * p.phase_window * fps));
}

// The transition patch with `a` on side `side_a` and `b` on the opposite side.
Patch orientation(const Library& lib, const Patch& a, const Patch& b, Side side_a, const TransitionParams& p,
                  JsonObject& report) {
  const int blend = std::max(1, static_cast<int>(std::lround(p.blend_seconds * lib.motion.fps)));
  const int half = phase_half_window(p, lib.motion.fps);
  const BlendRules into_b{side_a, a.size_x, blend, half, &p}, into_a{opposite(side_a), a.size_x, blend, half, &p};
  DirectionStats sab, sba;
  const std::vector<Made> ab = connect_direction(lib, a, b, side_a, into_b, sab);
  if (ab.empty()) throw Error(no_connection(a, b, side_a, p));
  const std::vector<Made> ba = connect_direction(lib, b, a, opposite(side_a), into_a, sba);
  if (ba.empty()) throw Error(no_connection(b, a, opposite(side_a), p));
  Patch t;
  t.name = a.name + ">" + b.name + "@" + kSideNames[static_cast<int>(side_a)];
  t.kind = PatchKind::Transition;
  t.motion_type = a.motion_type + ">" + b.motion_type;
  t.size_x = a.size_x;
  t.size_y = a.size_y;
  t.open_sides = static_cast<std::uint8_t>(straight_mask(side_a));
  add_direction(t, a, b, ab, blend);
  add_direction(t, b, a, ba, blend);
  for (int m = 1; m < 16; ++m)
    if ((m & t.open_sides) == t.open_sides) t.complete_masks = static_cast<std::uint16_t>(t.complete_masks | (1u << m));
  report.add("name", t.name).add("side_" + a.name, kSideNames[static_cast<int>(side_a)])
      .add(a.name + "_to_" + b.name, direction_report(sab, distinct_entries(ab)))
      .add(b.name + "_to_" + a.name, direction_report(sba, distinct_entries(ba)));
  return t;
}

}  // namespace

void validate_transition_params(const TransitionParams& p) {
  auto in = [](double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; };
  require(in(p.blend_seconds, 1e-6, 10), "transition parameter blend_seconds must be in (0, 10] s");
  require(in(p.max_position_edit, 0, 10), "transition parameter max_position_edit must be in [0, 10] m");
  require(in(p.max_heading_edit, 0, kPi), "transition parameter max_heading_edit must be in [0, pi] rad");
  require(in(p.inside_tolerance, 0, 10), "transition parameter inside_tolerance must be in [0, 10] m");
  require(in(p.switch_begin, 0, 1) && p.switch_begin < 1, "transition parameter switch_begin must be in [0, 1)");
  require(in(p.switch_end, 0, 1) && p.switch_end > p.switch_begin,
          "transition parameter switch_end must be in (switch_begin, 1]");
  require(in(p.phase_window, 0, 1), "transition parameter phase_window must be in [0, 1] s");
  require(p.max_connections_per_entry >= 1 && p.max_connections_per_entry <= 1000,
          "transition parameter max_connections_per_entry must be in [1, 1000]");
}

TransitionBuild build_transition(const Library& lib, const std::string& a_name, const std::string& b_name,
                                 const TransitionParams& p) {
  validate_transition_params(p);
  const Patch& a = tile_named(lib, a_name);
  const Patch& b = tile_named(lib, b_name);
  require(a_name != b_name, "build-transition: the two tile types are the same ('" + a_name + "'); name two tiles");
  require(std::fabs(a.size_x - b.size_x) <= 1e-4f * std::max(1.0f, a.size_x),
          "build-transition: tiles '" + a_name + "' (" + JsonObject::number(a.size_x) + " m) and '" + b_name + "' (" +
              JsonObject::number(b.size_x) + " m) differ in size; a layout has one cell size, rebuild one of them");
  TransitionBuild out;
  std::string list;
  for (int s = 0; s < 4; ++s) {
    JsonObject one;
    out.patches.push_back(orientation(lib, a, b, static_cast<Side>(s), p, one));
    list += (s ? ", " : "") + one.str();
  }
  JsonObject r;
  const int frames = 2 * phase_half_window(p, lib.motion.fps) + 1;
  r.add("from", a_name).add("to", b_name).add("blend_seconds", p.blend_seconds).add("phase_window", p.phase_window)
      .add("phase", "pose similarity over " + std::to_string(frames) + " frames (the library stores no foot contacts)")
      .raw("orientations", "[" + list + "]");
  out.report = r.str();
  return out;
}

Library with_transitions(const Library& lib, const TransitionBuild& build) {
  Library out = lib;
  for (const Patch& t : build.patches) {
    auto same = std::find_if(out.patches.begin(), out.patches.end(), [&](const Patch& q) { return q.name == t.name; });
    if (same != out.patches.end()) {
      require(same->kind == PatchKind::Transition,
              "build-transition: the library already has a " + std::string("patch named '") + t.name +
                  "' that is not a transition; rename it");
      *same = t;
    } else {
      out.patches.push_back(t);
    }
  }
  return out;
}

}  // namespace mp
