#include "tiles/tile_check.h"

#include <cmath>
#include <random>
#include <unordered_set>

#include "common/error.h"
#include "tiles/strong_components.h"

namespace mp {

namespace {

bool open_side(int mask, Side s) { return (mask >> static_cast<int>(s)) & 1; }

void require_indices(const Patch& t) {
  for (const Connection& c : t.connections) {
    require(c.entry >= 0 && c.entry < static_cast<int>(t.entries.size()) && c.exit >= 0 &&
                c.exit < static_cast<int>(t.exits.size()),
            "tile check: connection end out of range");
    require(c.first_sample >= 0 && c.sample_count >= 0 &&
                static_cast<size_t>(c.first_sample) + c.sample_count <= t.samples.size(),
            "tile check: connection samples out of range");
  }
  for (const Portal& x : t.exits)
    require(x.partner >= -1 && x.partner < static_cast<int>(t.entries.size()), "tile check: partner out of range");
}

// Per connection: its first sample near the entry, its end (or the next
// frame) near the exit, every sample inside the tile; and which exit sides
// each entry reaches.
void check_samples(const Patch& t, double tol, TileCheck& r) {
  const double size = t.size_x;
  std::vector<unsigned> sides(t.entries.size(), 0);
  for (const Connection& c : t.connections) {
    sides[c.entry] |= 1u << static_cast<int>(t.exits[c.exit].side);
    if (c.sample_count == 0) {
      ++r.samples_off_entry;
      continue;
    }
    const RootSample* s = &t.samples[c.first_sample];
    const Portal& e = t.entries[c.entry];
    const Portal& x = t.exits[c.exit];
    const double g0 = std::hypot(s[0].x - e.x, s[0].y - e.y);
    r.max_entry_gap = std::max(r.max_entry_gap, g0);
    if (g0 > tol) ++r.samples_off_entry;
    // Where the next frame would be: the last sample plus the last step.
    const RootSample& last = s[c.sample_count - 1];
    double nx = last.x, ny = last.y;
    if (c.sample_count > 1) {
      nx += last.x - s[c.sample_count - 2].x;
      ny += last.y - s[c.sample_count - 2].y;
    }
    const double g1 = std::min<double>(std::hypot(nx - x.x, ny - x.y), std::hypot(last.x - x.x, last.y - x.y));
    r.max_exit_gap = std::max(r.max_exit_gap, g1);
    if (g1 > tol) ++r.samples_off_exit;
    for (int i = 0; i < c.sample_count; ++i) {
      if (s[i].x < -tol || s[i].x > size + tol || s[i].y < -tol || s[i].y > size + tol) {
        ++r.samples_outside;
        break;
      }
    }
  }
  for (size_t e = 0; e < sides.size(); ++e) {
    const int side = static_cast<int>(t.entries[e].side) % 4;
    // Lanes: straight on (and back); a turn tile (no U-turn at all): all but back; else omni.
    const unsigned need = r.lanes ? (r.lane_back ? 1u << side : 0u) | (1u << ((side + 2) % 4))
                          : r.turns ? 0xFu & ~(1u << side) : 0xFu;
    if ((sides[e] & need) != need) ++r.entries_missing_a_side;
  }
}

// Every connection leaves along the axis it came in by (straight on or back).
bool is_lane_tile(const Patch& t) {
  if (t.connections.empty()) return false;
  for (const Connection& c : t.connections)
    if ((static_cast<int>(t.entries[c.entry].side) - static_cast<int>(t.exits[c.exit].side)) % 2 != 0) return false;
  return true;
}

// Whether some connection turns back (lanes with dead ends), and the
// networks expected: one per axis with entries, or without U-turns one per
// side with entries (each direction of travel on its own).
bool has_back(const Patch& t) {
  for (const Connection& c : t.connections)
    if (t.entries[c.entry].side == t.exits[c.exit].side) return true;
  return false;
}

int lane_networks(const Patch& t, bool back) {
  bool seen[4] = {false, false, false, false};
  for (const Portal& e : t.entries) seen[static_cast<int>(e.side) % (back ? 2 : 4)] = true;
  return seen[0] + seen[1] + seen[2] + seen[3];
}

// Every exit's partner: an entry on the opposite side at the same boundary
// point and heading as seen from the neighbouring tile.
void check_partners(const Patch& t, TileCheck& r) {
  const double size = t.size_x;
  for (const Portal& x : t.exits) {
    if (x.partner < 0) {
      ++r.exits_without_partner;
      continue;
    }
    const Portal& e = t.entries[x.partner];
    if (e.side != opposite(x.side)) {
      ++r.partner_mismatches;
      continue;
    }
    double ex = x.x, ey = x.y;
    if (x.side == Side::East) ex -= size;
    if (x.side == Side::West) ex += size;
    if (x.side == Side::North) ey -= size;
    if (x.side == Side::South) ey += size;
    if (std::hypot(ex - e.x, ey - e.y) > 1e-4 || std::abs(std::remainder(x.heading - e.heading, 2 * M_PI)) > 1e-4)
      ++r.partner_mismatches;
  }
}

// Strongly connected components of the entry/exit graph: entries 0..n-1,
// exits n..n+m-1 (connections entry -> exit, partners exit -> entry).
void count_components(const Patch& t, TileCheck& r) {
  const int n = r.entries, m = r.exits;
  std::vector<std::int64_t> offsets(static_cast<size_t>(n + m) + 1, 0);
  for (const Connection& c : t.connections) ++offsets[c.entry + 1];
  for (int x = 0; x < m; ++x)
    if (t.exits[x].partner >= 0) ++offsets[n + x + 1];
  for (int v = 0; v < n + m; ++v) offsets[v + 1] += offsets[v];
  std::vector<int> targets(static_cast<size_t>(offsets.back()));
  std::vector<std::int64_t> fill(offsets.begin(), offsets.end() - 1);
  for (const Connection& c : t.connections) targets[fill[c.entry]++] = n + c.exit;
  for (int x = 0; x < m; ++x)
    if (t.exits[x].partner >= 0) targets[fill[n + x]++] = t.exits[x].partner;
  if (n + m > 0) strong_components(offsets, targets, &r.components);
}

// Masks under which every entry on an open side has a connection to an open side.
std::uint16_t complete_masks(const Patch& t) {
  std::uint16_t out = 0;
  for (int mask = 1; mask < 16; ++mask) {
    std::vector<char> ok(t.entries.size(), 0);
    for (const Connection& c : t.connections)
      if (open_side(mask, t.entries[c.entry].side) && open_side(mask, t.exits[c.exit].side)) ok[c.entry] = 1;
    bool complete = false;
    for (size_t e = 0; e < t.entries.size(); ++e) {
      if (!open_side(mask, t.entries[e].side)) continue;
      complete = ok[e];
      if (!complete) break;
    }
    if (complete) out = static_cast<std::uint16_t>(out | (1u << mask));
  }
  return out;
}

}  // namespace

TileCheck check_tile(const Patch& t, double tol) {
  require(t.kind == PatchKind::Tile, "tile check: patch '" + t.name + "' is not a tile");
  require_indices(t);
  TileCheck r;
  r.entries = static_cast<int>(t.entries.size());
  r.exits = static_cast<int>(t.exits.size());
  r.connections = static_cast<int>(t.connections.size());
  r.lanes = is_lane_tile(t);
  r.turns = !r.lanes && !t.connections.empty() && !has_back(t);
  if (r.lanes) {
    r.lane_back = has_back(t);
    r.expected_components = lane_networks(t, r.lane_back);
  }
  check_samples(t, tol, r);
  check_partners(t, r);
  count_components(t, r);
  r.complete_masks = complete_masks(t);
  return r;
}

RandomWalk random_walk(const Patch& t, std::int64_t transitions, std::uint64_t seed, int mask) {
  require(t.kind == PatchKind::Tile, "random walk: patch '" + t.name + "' is not a tile");
  require(mask == 5 || mask == 10 || mask == 15,
          "random walk: mask must be 15 (omni), 5 (south-north) or 10 (east-west): a plane of one tile kind "
          "only connects when every open side faces an open side");
  require(transitions >= 0, "random walk: transitions must be >= 0");
  require_indices(t);
  RandomWalk r;
  const int n = static_cast<int>(t.entries.size());
  // Connections valid in `mask`, grouped by entry.
  std::vector<int> start(static_cast<size_t>(n) + 1, 0), list;
  for (const Connection& c : t.connections)
    if ((c.valid_masks >> mask) & 1) ++start[c.entry + 1];
  for (int e = 0; e < n; ++e) start[e + 1] += start[e];
  list.resize(static_cast<size_t>(start.back()));
  std::vector<int> fill(start.begin(), start.end() - 1);
  for (size_t i = 0; i < t.connections.size(); ++i) {
    const Connection& c = t.connections[i];
    if ((c.valid_masks >> mask) & 1) list[fill[c.entry]++] = static_cast<int>(i);
  }
  std::vector<int> open_entries;
  for (int e = 0; e < n; ++e)
    if (open_side(mask, t.entries[e].side)) open_entries.push_back(e);
  if (open_entries.empty()) {
    r.dead_ends = transitions > 0 ? 1 : 0;
    return r;
  }
  std::mt19937_64 rng(seed);
  auto pick = [&](int k) { return static_cast<int>(std::uniform_int_distribution<int>(0, k - 1)(rng)); };
  int entry = open_entries[pick(static_cast<int>(open_entries.size()))];
  long long cx = 0, cy = 0;
  std::unordered_set<long long> seen;
  seen.insert(0);
  while (r.transitions < transitions) {
    const int k = start[entry + 1] - start[entry];
    if (k == 0) {
      ++r.dead_ends;
      entry = open_entries[pick(static_cast<int>(open_entries.size()))];
      if (r.dead_ends > transitions) break;
      continue;
    }
    const Connection& c = t.connections[list[start[entry] + pick(k)]];
    r.frames += c.sample_count;
    r.jumps += c.jumps;
    const Portal& x = t.exits[c.exit];
    if (x.partner < 0 || !open_side(mask, x.side)) {
      ++r.dead_ends;
      entry = open_entries[pick(static_cast<int>(open_entries.size()))];
      continue;
    }
    switch (x.side) {
      case Side::South: --cy; break;
      case Side::East: ++cx; break;
      case Side::North: ++cy; break;
      case Side::West: --cx; break;
      default: break;
    }
    ++r.transitions;
    r.max_distance = static_cast<int>(std::max<long long>(r.max_distance, std::max(std::llabs(cx), std::llabs(cy))));
    if (seen.size() < 1000000) seen.insert(cx * 4000037LL + cy);
    entry = x.partner;
  }
  r.distinct_tiles = static_cast<int>(seen.size());
  return r;
}

}  // namespace mp
