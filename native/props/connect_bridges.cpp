// connect_prop's second phase (connect_floor.h find_bridges): bridges into
// and out of a placed prop, cut from the floor tile's own connections, with
// the thresholds widened within their bounds when a direction finds none.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <map>
#include <set>
#include <tuple>
#include <utility>

#include "common/error.h"
#include "props/connect_floor.h"
#include "props/connect_report.h"
#include "props/pose_distance.h"
#include "tiles/ground_path.h"

namespace mp::props {

namespace {

struct Candidate {
  // key
  int cell, part, portal, group;  // group: the tile entry (in) or tile exit (out) the bridge starts or ends at
  double cost;
  int conn, sample;               // cut sample index in Patch::samples
  int report;                     // index of its portal in the direction's portal list
  double dx, dy, dyaw, arc, pose;
  // Through the library's motion (motion_portal): the tile samples
  // [via_from, via_to) of connection via_conn of cell via_cell's tile, moved
  // by `via` (tile frame -> world, turned by via_turn); the cut `sample` is
  // then the floor connection's sample bent onto the jump.
  int via_cell = -1, via_conn = -1, via_from = 0, via_to = 0;
  Frame2 via{};
  double jump_pose = 0;
  bool operator<(const Candidate& o) const {
    return std::tie(cell, part, portal, group, cost, conn, sample) <
           std::tie(o.cell, o.part, o.portal, o.group, o.cost, o.conn, o.sample);
  }
  bool same_key(const Candidate& o) const {
    return cell == o.cell && part == o.part && portal == o.portal && group == o.group;
  }
};

struct Kept {
  double cost;
  int report;
  Bridge bridge;
};

class BridgeSearch {
 public:
  BridgeSearch(Floor& floor, const PlacedProp& prop, const JointClearance& body, const FramePositions& table,
               const ConnectParams& params)
      : floor_(floor), prop_(prop), body_(body), pose_(floor.lib().motion, table, params.joint_weights, params.pose_metric),
        jump_(floor.lib().motion, table, params.joint_weights, params.pose_metric),
        F_(floor.lib().motion.frame_count()), clear2_(params.clearance * params.clearance) {}

  // The one-cut bridges of one direction at thresholds `cur`; reps: one per portal.
  std::vector<Kept> one_cut(bool into, const ConnectParams& cur, std::vector<PortalReport>& reps) {
    cur_ = cur;
    const std::vector<WorldPortal>& portals = into ? prop_.entries : prop_.exits;
    reps.assign(portals.size(), PortalReport{});
    for (size_t k = 0; k < portals.size(); ++k) {
      reps[k].into_patch = into;
      reps[k].part = portals[k].part;
      reps[k].portal = portals[k].index;
      reps[k].x = static_cast<float>(portals[k].x);
      reps[k].y = static_cast<float>(portals[k].y);
    }
    std::vector<Candidate> cands;
    for (size_t pi = 0; pi < portals.size(); ++pi) search_portal(portals[pi], static_cast<int>(pi), into, cands, reps[pi]);
    std::sort(cands.begin(), cands.end());
    return cheapest_clear(cands, into, reps);
  }

  // The bridges of the direction one_cut searched last (at its thresholds):
  // with `motion`, portals left with few also search the library's motion
  // (ConnectParams::motion_search_below); capped per portal, counted in reps.
  std::vector<Bridge> finish(bool into, std::vector<Kept> kept, std::vector<PortalReport>& reps, bool motion) {
    const std::vector<WorldPortal>& portals = into ? prop_.entries : prop_.exits;
    if (motion && cur_.motion_search_below > 0) add_motion_bridges(portals, into, kept, reps);
    if (cur_.max_bridges_per_portal > 0) kept = cap_per_portal(std::move(kept), cur_.max_bridges_per_portal);
    std::vector<Bridge> found;
    for (Kept& k : kept) {
      ++reps[static_cast<size_t>(k.report)].bridges;
      if (k.bridge.jump >= 0) ++reps[static_cast<size_t>(k.report)].motion_bridges;
      found.push_back(std::move(k.bridge));
    }
    return found;
  }

 private:
  void tolerances(double arc, double& tp, double& th) const {
    tp = std::min(cur_.max_position_edit, cur_.position_edit_per_metre * arc);
    th = std::min(cur_.max_heading_edit, cur_.heading_edit_per_metre * arc);
  }
  void search_portal(const WorldPortal& q, int pi, bool into, std::vector<Candidate>& cands, PortalReport& rep);
  void search_cell(const WorldPortal& q, int pi, int cell, bool into, std::vector<Candidate>& cands,
                   PortalReport& rep);
  std::vector<Kept> cheapest_clear(const std::vector<Candidate>& cands, bool into, std::vector<PortalReport>& reps);
  static std::vector<Kept> cap_per_portal(std::vector<Kept> kept, int cap);
  bool make_bridge(const Candidate& c, bool into, Bridge& b);
  bool place_via(const Candidate& c, std::vector<RootSample>& out) const;
  void add_motion_bridges(const std::vector<WorldPortal>& portals, bool into, std::vector<Kept>& kept,
                          std::vector<PortalReport>& reps);
  void motion_portal(const WorldPortal& q, int pi, bool into, std::vector<Candidate>& cands);
  void follow(const WorldPortal& q, int pi, bool into, int home, const TileIndex::Rec& start, double pose,
              std::vector<Candidate>& cands);
  void junction(const Candidate& piece, bool into, double X, double Y, double H, int frame, double arc,
                std::vector<Candidate>& cands);
  using Key = std::tuple<int, int, int, int>;  // cell, part, portal, group

  Floor& floor_;
  const PlacedProp& prop_;
  const JointClearance& body_;
  PoseDistance pose_;
  PoseDistance jump_;  // to the frame of a motion piece's sample at a candidate jump
  std::set<Key> have_;  // keys with a one-cut bridge (motion bridges only fill the others)
  std::set<Key> portal_keys_;  // keys the current portal's motion candidates cover
  std::map<std::pair<Key, int>, size_t> motion_slot_;  // (key, floor connection) -> its motion candidate
  const int F_;
  const double clear2_;
  ConnectParams cur_;
  std::vector<float> pose_memo_;  // per frame: pose distance to the current portal's, -1 not yet
  std::vector<std::int32_t> best_of_, touched_;  // per connection: its candidate for this (portal, cell), -1 none
  std::vector<double> arcs_;
  std::vector<double> jump_memo_;  // per frame: distance to the current jump's frame, -1 not yet
  std::vector<std::int32_t> jump_touched_;

  // Pose distance of `frame` to the prepared jump frame, once per frame and junction.
  double jump_distance(std::int32_t frame) {
    if (jump_memo_.empty()) jump_memo_.assign(static_cast<size_t>(F_), -1.0);
    double& m = jump_memo_[static_cast<size_t>(frame)];
    if (m < 0) {
      m = jump_.to_target_below(frame, cur_.pose_threshold);  // only a distance below it is used
      jump_touched_.push_back(frame);
    }
    return m;
  }
};

// Candidates of one portal in every present cell whose samples can lie
// within reach of it.
void BridgeSearch::search_portal(const WorldPortal& q, int pi, bool into, std::vector<Candidate>& cands,
                                 PortalReport& rep) {
  pose_memo_.assign(static_cast<size_t>(F_), -1.0f);
  pose_.prepare(q.pose_frame);
  int i0, i1, j0, j1;
  floor_.cells_near(q.x, q.y, q.x, q.y, cur_.max_position_edit + TileIndex::kMargin, i0, i1, j0, j1);
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) {
      const int cell = floor_.layout().index(i, j);
      if (!floor_.present(cell) || floor_.mask(cell) == 0) continue;
      search_cell(q, pi, cell, into, cands, rep);
    }
}

// Each usable connection of the cell offers one cut near the portal: its
// cheapest sample within the edit tolerance whose pose matches.
void BridgeSearch::search_cell(const WorldPortal& q, int pi, int cell, bool into, std::vector<Candidate>& cands,
                               PortalReport& rep) {
  const Patch& tile = floor_.tile(cell);
  const TileIndex& ix = floor_.index(cell);
  const std::vector<char>& ok = floor_.usable(cell);
  if (best_of_.size() < tile.connections.size()) best_of_.resize(tile.connections.size(), -1);
  const double lx = q.x - floor_.cell_x(cell), ly = q.y - floor_.cell_y(cell);
  ix.for_each_near(lx, ly, cur_.max_position_edit, q.heading, cur_.max_heading_edit, [&](const TileIndex::Rec& rec,
                                                                                           double d2) {
    if (!ok[static_cast<size_t>(rec.conn)]) return;
    const double d = std::sqrt(d2);
    const double dyaw = wrap_angle(q.heading - rec.yaw);
    if (std::abs(dyaw) > cur_.max_heading_edit) return;
    const double arc = into ? rec.arc : ix.arc_to_end(rec);
    if (arc < cur_.min_length) return;
    double tp, th;
    tolerances(arc, tp, th);
    if (d > tp || std::abs(dyaw) > th) return;
    const RootSample& rs = tile.samples[static_cast<size_t>(rec.sample)];
    if (rs.frame < 0 || rs.frame >= F_)
      fail("connect: tile '" + tile.name + "' sample frame " + std::to_string(rs.frame) + " outside the library motion");
    float& memo = pose_memo_[static_cast<size_t>(rs.frame)];
    if (memo < 0) memo = static_cast<float>(pose_.to_target(rs.frame));
    const double pd = memo;
    ++rep.near_samples;
    if (rep.closest_pose < 0 || pd < rep.closest_pose) rep.closest_pose = static_cast<float>(pd);
    if (pd >= cur_.pose_threshold) return;
    ++rep.pose_matches;
    const Connection& cn = tile.connections[static_cast<size_t>(rec.conn)];
    const double cost = (tp > 0 ? d / tp : 0) + (th > 0 ? std::abs(dyaw) / th : 0) + pd / cur_.pose_threshold;
    // One cut per connection and portal (neighbouring cuts of one
    // connection differ by a few centimetres; keeping them all only
    // multiplies the work).
    std::int32_t& slot = best_of_[static_cast<size_t>(rec.conn)];
    if (slot >= 0) {
      if (cands[static_cast<size_t>(slot)].cost <= cost) return;
    } else {
      slot = static_cast<std::int32_t>(cands.size());
      touched_.push_back(rec.conn);
      cands.emplace_back();
    }
    cands[static_cast<size_t>(slot)] = Candidate{cell,  q.part,   q.index,    into ? cn.entry : cn.exit,
                                                 cost,  rec.conn, rec.sample, pi,
                                                 lx - rs.x, ly - rs.y, dyaw, arc, pd};
  });
  for (std::int32_t k : touched_) best_of_[static_cast<size_t>(k)] = -1;
  touched_.clear();
}

// Per (cell, part, portal, group) in cost order: the first candidate whose
// bridge keeps clear of the solids.
std::vector<Kept> BridgeSearch::cheapest_clear(const std::vector<Candidate>& cands, bool into,
                                               std::vector<PortalReport>& reps) {
  std::vector<Kept> kept;
  for (size_t a = 0; a < cands.size();) {
    size_t b = a;
    while (b < cands.size() && cands[b].same_key(cands[a])) ++b;
    for (size_t k = a; k < b; ++k) {
      Bridge br;
      if (make_bridge(cands[k], into, br)) {
        kept.push_back({cands[k].cost, cands[k].report, std::move(br)});
        break;
      }
      ++reps[static_cast<size_t>(cands[k].report)].through_solid;
    }
    a = b;
  }
  return kept;
}

// The `cap` cheapest bridges of every portal.
std::vector<Kept> BridgeSearch::cap_per_portal(std::vector<Kept> kept, int cap) {
  std::stable_sort(kept.begin(), kept.end(), [](const Kept& x, const Kept& y) {
    return std::tie(x.bridge.part, x.bridge.portal, x.cost) < std::tie(y.bridge.part, y.bridge.portal, y.cost);
  });
  std::vector<Kept> capped;
  int count = 0;
  for (size_t k = 0; k < kept.size(); ++k) {
    const bool same =
        k > 0 && kept[k - 1].bridge.part == kept[k].bridge.part && kept[k - 1].bridge.portal == kept[k].bridge.portal;
    count = same ? count + 1 : 1;
    if (count <= cap) capped.push_back(std::move(kept[k]));
  }
  return capped;
}

// Edited world samples of a candidate; false when the pelvis path comes
// within `clearance` of a solid or a joint within `joint_clearance` of a box.
bool BridgeSearch::make_bridge(const Candidate& c, bool into, Bridge& b) {
  const double ox = floor_.cell_x(c.cell), oy = floor_.cell_y(c.cell);
  const Patch& tile = floor_.tile(c.cell);
  const Connection& cn = tile.connections[static_cast<size_t>(c.conn)];
  const int first = into ? cn.first_sample : c.sample;
  const int end = into ? c.sample : cn.first_sample + cn.sample_count;
  // Arc length of every played sample from the tile end (in: from the first
  // sample; out: to the last), and of the cut: the edit's weights.
  arcs_.assign(static_cast<size_t>(end - first) + 1, 0.0);
  auto step = [&](int s) {
    const RootSample& a = tile.samples[static_cast<size_t>(s)];
    const RootSample& z = tile.samples[static_cast<size_t>(s) + 1];
    const double dx = z.x - a.x, dy = z.y - a.y;
    return std::sqrt(dx * dx + dy * dy);
  };
  double full;
  if (into) {
    for (int s = first + 1; s <= end; ++s)
      arcs_[static_cast<size_t>(s - first)] = arcs_[static_cast<size_t>(s - first - 1)] + step(s - 1);
    full = arcs_[static_cast<size_t>(end - first)];
  } else {
    for (int s = end - 2; s >= first; --s)
      arcs_[static_cast<size_t>(s - first)] = arcs_[static_cast<size_t>(s - first + 1)] + step(s);
    full = arcs_[0];
  }
  b.samples.clear();
  b.samples.reserve(static_cast<size_t>(end - first));
  for (int s = first; s < end; ++s) {
    const double w = full > 0 ? arcs_[static_cast<size_t>(s - first)] / full : 1.0;
    const RootSample& rs = tile.samples[static_cast<size_t>(s)];
    const double X = ox + rs.x + c.dx * w, Y = oy + rs.y + c.dy * w;
    for (const PlacedSolid& sol : prop_.solids)
      if (sol.distance2(X, Y) < clear2_) return false;
    RootSample o;
    o.frame = rs.frame;
    o.x = static_cast<float>(X);
    o.y = static_cast<float>(Y);
    o.yaw = static_cast<float>(wrap_angle(rs.yaw + c.dyaw * w));
    b.samples.push_back(o);
  }
  if (c.via_conn >= 0) {
    std::vector<RootSample> via;
    if (!place_via(c, via)) return false;
    b.jump = into ? static_cast<std::int32_t>(b.samples.size()) : static_cast<std::int32_t>(via.size());
    b.samples.insert(into ? b.samples.end() : b.samples.begin(), via.begin(), via.end());
    b.via_cell = c.via_cell;
    b.via_conn = c.via_conn;
    b.via_first = c.via_from;
    b.jump_pose_distance = static_cast<float>(c.jump_pose);
  }
  // The whole body, from the patch end (where the prop is near and a
  // rejected candidate fails soonest) to the tile end.
  const int n = static_cast<int>(b.samples.size());
  for (int k = 0; k < n; ++k) {
    const RootSample& o = b.samples[static_cast<size_t>(into ? n - 1 - k : k)];
    if (!body_.clear(o.frame, o.x, o.y, o.yaw)) return false;
  }
  b.into_patch = into;
  b.cell = c.cell;
  b.tile_conn = c.conn;
  b.tile_entry = cn.entry;
  b.part = c.part;
  b.portal = c.portal;
  b.edit_dx = static_cast<float>(c.dx);
  b.edit_dy = static_cast<float>(c.dy);
  b.edit_dyaw = static_cast<float>(c.dyaw);
  b.pose_distance = static_cast<float>(c.pose);
  return true;
}


// ---- bridges through the library's motion ----------------------------------

// The moved samples of a candidate's motion piece; false when the pelvis
// path comes within `clearance` of a solid.
bool BridgeSearch::place_via(const Candidate& c, std::vector<RootSample>& out) const {
  const Patch& tile = floor_.tile(c.via_cell);
  const double turn = c.via.yaw;
  out.clear();
  for (int t = c.via_from; t < c.via_to; ++t) {
    const RootSample& rs = tile.samples[static_cast<size_t>(t)];
    RootSample o;
    double X, Y;
    c.via.to_world(rs.x, rs.y, X, Y);
    for (const PlacedSolid& sol : prop_.solids)
      if (sol.distance2(X, Y) < clear2_) return false;
    o.frame = rs.frame;
    o.x = static_cast<float>(X);
    o.y = static_cast<float>(Y);
    o.yaw = static_cast<float>(wrap_angle(rs.yaw + turn));
    out.push_back(o);
  }
  return true;
}

// Portals with fewer than motion_search_below bridges: two-piece bridges
// for the (cell, tile end, portal) keys no one-cut bridge serves, the
// cheapest first, until the portal has motion_search_below.
void BridgeSearch::add_motion_bridges(const std::vector<WorldPortal>& portals, bool into, std::vector<Kept>& kept,
                                      std::vector<PortalReport>& reps) {
  std::vector<int> count(portals.size(), 0);
  have_.clear();
  for (const Kept& k : kept) {
    ++count[static_cast<size_t>(k.report)];
    const Connection& cn = floor_.tile(k.bridge.cell).connections[static_cast<size_t>(k.bridge.tile_conn)];
    have_.insert(Key{k.bridge.cell, k.bridge.part, k.bridge.portal, into ? cn.entry : cn.exit});
  }
  std::vector<Candidate> cands;
  for (size_t pi = 0; pi < portals.size(); ++pi)
    if (count[pi] < cur_.motion_search_below) motion_portal(portals[pi], static_cast<int>(pi), into, cands);
  motion_slot_.clear();
  // Per portal, cheapest first, one per key, until the portal has
  // motion_search_below bridges (the body test is the costly part).
  std::sort(cands.begin(), cands.end(), [](const Candidate& a, const Candidate& b) {
    return std::tie(a.report, a.cost, a.cell, a.part, a.portal, a.group, a.conn, a.sample) <
           std::tie(b.report, b.cost, b.cell, b.part, b.portal, b.group, b.conn, b.sample);
  });
  // At most 4 body tests per bridge still wanted: candidates that fail
  // pass near the solid, and the next ones mostly do too.
  std::vector<int> tries(portals.size(), 0);
  for (const Candidate& c : cands) {
    const size_t r = static_cast<size_t>(c.report);
    int& n = count[r];
    const Key key{c.cell, c.part, c.portal, c.group};
    if (n >= cur_.motion_search_below || tries[r] >= 4 * cur_.motion_search_below || have_.count(key)) continue;
    ++tries[r];
    Bridge br;
    if (!make_bridge(c, into, br)) {
      ++reps[r].through_solid;
      continue;
    }
    kept.push_back({c.cost, c.report, std::move(br)});
    have_.insert(key);
    ++n;
  }
}

// The motion pieces of one portal: tile samples whose frame is among the
// motion_candidates closest to the portal's pose (below pose_threshold),
// the ones with the longest motion on the floor side first.
void BridgeSearch::motion_portal(const WorldPortal& q, int pi, bool into, std::vector<Candidate>& cands) {
  const int home = floor_.cell_at(q.x, q.y);
  if (home < 0 || !floor_.present(home)) return;
  const TileIndex& ix = floor_.index(home);
  pose_.prepare(q.pose_frame);
  std::vector<std::pair<double, std::int32_t>> close;
  for (std::int32_t f : ix.frames()) {
    const double d = pose_.to_target_below(f, cur_.pose_threshold);
    if (d < cur_.pose_threshold) close.emplace_back(d, f);
  }
  const size_t K = std::min(close.size(), static_cast<size_t>(cur_.motion_candidates));
  std::partial_sort(close.begin(), close.begin() + static_cast<std::ptrdiff_t>(K), close.end());
  constexpr size_t kPerFrame = 2;  // connections playing one frame mostly share the motion around it
  // Bounded: pieces go in order of their pose match, and once the portal's
  // candidates cover as many keys as add_motion_bridges may test (4 per
  // bridge wanted), the later (worse matching) pieces are not followed. A
  // trade: a later piece's jump might have been cheaper.
  portal_keys_.clear();
  const size_t enough = 4 * static_cast<size_t>(cur_.motion_search_below);
  for (size_t k = 0; k < K && portal_keys_.size() < enough; ++k) {
    std::vector<std::pair<double, TileIndex::Rec>> recs;
    ix.for_each_playing(close[k].second, [&](const TileIndex::Rec& r) {
      recs.emplace_back(-(into ? r.arc : ix.arc_to_end(r)), r);
    });
    const size_t n = std::min(recs.size(), kPerFrame);
    std::partial_sort(recs.begin(), recs.begin() + static_cast<std::ptrdiff_t>(n), recs.end(),
                      [](const auto& a, const auto& b) {
                        return std::tie(a.first, a.second.conn, a.second.sample) <
                               std::tie(b.first, b.second.conn, b.second.sample);
                      });
    for (size_t r = 0; r < n; ++r) follow(q, pi, into, home, recs[r].second, close[k].first, cands);
  }
}

// Place the piece so `start` lands on the portal and walk it away from the
// patch (into: back in time) up to motion_search_length, trying a jump from
// (to) the floor about every kJumpStep of root arc.
void BridgeSearch::follow(const WorldPortal& q, int pi, bool into, int home, const TileIndex::Rec& start, double pose,
                          std::vector<Candidate>& cands) {
  constexpr double kJumpStep = 0.2;  // [m]
  const Patch& tile = floor_.tile(home);
  const Connection& cn = tile.connections[static_cast<size_t>(start.conn)];
  const RootSample& c0 = tile.samples[static_cast<size_t>(start.sample)];
  Candidate piece{};
  piece.part = q.part;
  piece.portal = q.index;
  piece.report = pi;
  piece.pose = pose;
  piece.via_cell = home;
  piece.via_conn = start.conn;
  const double turn = wrap_angle(q.heading - c0.yaw), co = std::cos(turn), si = std::sin(turn);
  piece.via = Frame2{q.x - (co * c0.x - si * c0.y), q.y - (si * c0.x + co * c0.y), co, si, turn};
  const int lo = cn.first_sample, hi = cn.first_sample + cn.sample_count - 1;
  double arc = 0, tried = 0;
  for (int s = start.sample, t = s + (into ? -1 : 1); t >= lo && t <= hi; s = t, t += into ? -1 : 1) {
    const RootSample& a = tile.samples[static_cast<size_t>(s)];
    const RootSample& z = tile.samples[static_cast<size_t>(t)];
    arc += std::hypot(z.x - a.x, z.y - a.y);
    if (arc > cur_.motion_search_length) break;
    double X, Y;
    piece.via.to_world(z.x, z.y, X, Y);
    bool near_solid = false;
    for (const PlacedSolid& sol : prop_.solids) near_solid = near_solid || sol.distance2(X, Y) < clear2_;
    if (near_solid) break;  // every longer piece passes here too
    if (arc < tried + kJumpStep) continue;
    tried = arc;
    piece.via_from = into ? t : start.sample;
    piece.via_to = into ? start.sample : t;
    junction(piece, into, X, Y, wrap_angle(z.yaw + turn), z.frame, arc, cands);
  }
}

// Floor connections that can be bent onto the piece's sample (X, Y, H,
// frame): into, a prefix from its tile entry ending there; out, a suffix
// from there to its tile exit. One candidate per (key, floor connection).
void BridgeSearch::junction(const Candidate& piece, bool into, double X, double Y, double H, int frame, double arc,
                            std::vector<Candidate>& cands) {
  jump_.prepare(frame);
  for (std::int32_t f : jump_touched_) jump_memo_[static_cast<size_t>(f)] = -1.0;
  jump_touched_.clear();
  int i0, i1, j0, j1;
  floor_.cells_near(X, Y, X, Y, cur_.max_position_edit + TileIndex::kMargin, i0, i1, j0, j1);
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) {
      const int cell = floor_.layout().index(i, j);
      if (!floor_.present(cell) || floor_.mask(cell) == 0) continue;
      const Patch& tile = floor_.tile(cell);
      const TileIndex& ix = floor_.index(cell);
      const std::vector<char>& ok = floor_.usable(cell);
      const double lx = X - floor_.cell_x(cell), ly = Y - floor_.cell_y(cell);
      ix.for_each_near(lx, ly, cur_.max_position_edit, H, cur_.max_heading_edit, [&](const TileIndex::Rec& rec,
                                                                                     double d2) {
        if (!ok[static_cast<size_t>(rec.conn)]) return;
        const double floor_arc = into ? rec.arc : ix.arc_to_end(rec);
        if (floor_arc + arc < cur_.min_length) return;
        double tp, th;
        tolerances(floor_arc, tp, th);
        const double d = std::sqrt(d2), dyaw = wrap_angle(H - rec.yaw);
        if (d > tp || std::abs(dyaw) > th) return;
        const Connection& cn = tile.connections[static_cast<size_t>(rec.conn)];
        const Key key{cell, piece.part, piece.portal, into ? cn.entry : cn.exit};
        if (have_.count(key)) return;
        // One more unit of cost: a jump is a worse join than one cut. The
        // pose distance (the costly part) only when the candidate can still
        // win its slot: the cost without it is a lower bound.
        const double bound = 1.0 + (tp > 0 ? d / tp : 0) + (th > 0 ? std::abs(dyaw) / th : 0) +
                             piece.pose / cur_.pose_threshold;
        const auto old = motion_slot_.find(std::make_pair(key, rec.conn));
        if (old != motion_slot_.end() && cands[old->second].cost <= bound - 1e-9) return;  // (rounding)
        const double jp = jump_distance(rec.frame);
        if (jp >= cur_.pose_threshold) return;
        const double cost = 1.0 + (tp > 0 ? d / tp : 0) + (th > 0 ? std::abs(dyaw) / th : 0) +
                            (jp + piece.pose) / cur_.pose_threshold;
        const auto slot = motion_slot_.emplace(std::make_pair(key, rec.conn), cands.size());
        if (!slot.second && cands[slot.first->second].cost <= cost) return;
        if (slot.second) {
          cands.emplace_back();
          portal_keys_.insert(key);
        }
        const RootSample& rs = tile.samples[static_cast<size_t>(rec.sample)];
        Candidate c = piece;
        c.cell = cell;
        c.group = std::get<3>(key);
        c.cost = cost;
        c.conn = rec.conn;
        c.sample = rec.sample;
        c.dx = lx - rs.x;
        c.dy = ly - rs.y;
        c.dyaw = dyaw;
        c.arc = floor_arc + arc;
        c.jump_pose = jp;
        cands[slot.first->second] = c;
      });
    }
}

}  // namespace

void find_bridges(Floor& floor, const PlacedProp& prop, const JointClearance& body, const FramePositions& table,
                  const ConnectParams& params, const std::string& who, PropLinks& out) {
  BridgeSearch search(floor, prop, body, table, params);
  ConnectReport& report = out.report;
  // Each direction at the given thresholds, then widened step by step
  // (ConnectParams::widen_*) until a bridge is found or the bounds are reached.
  for (bool into : {true, false}) {
    const int d = into ? 0 : 1;
    std::vector<Kept> kept;
    std::vector<PortalReport> reps;
    for (int step = 0; step <= params.widen_steps; ++step) {
      const ConnectParams cur = widened(params, step);
      kept = search.one_cut(into, cur, reps);
      report.pose_threshold[d] = static_cast<float>(cur.pose_threshold);
      report.max_position_edit[d] = static_cast<float>(cur.max_position_edit);
      report.max_heading_edit[d] = static_cast<float>(cur.max_heading_edit);
      report.widen_steps[d] = step;
      if (!kept.empty() || (into ? prop.entries : prop.exits).empty()) break;
    }
    // The library's motion, at the thresholds the one-cut search ended with
    // (done last so it never changes how far a direction widens).
    const bool motion = params.motion_search_below > 0 && !(into ? prop.entries : prop.exits).empty();
    for (Bridge& b : search.finish(into, std::move(kept), reps, motion)) out.bridges.push_back(std::move(b));
    for (PortalReport& r : reps) report.portals.push_back(r);
  }
  explain_connect(report, params, who);
}

}  // namespace mp::props
