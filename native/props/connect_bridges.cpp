// connect_prop's second phase (connect_floor.h find_bridges): bridges into
// and out of a placed prop, cut from the floor tile's own connections, with
// the thresholds widened within their bounds when a direction finds none.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <tuple>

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
        F_(floor.lib().motion.frame_count()), clear2_(params.clearance * params.clearance) {}

  // The bridges of one direction at thresholds `cur`; reps: one per portal.
  std::vector<Bridge> direction(bool into, const ConnectParams& cur, std::vector<PortalReport>& reps) {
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
    std::vector<Kept> kept = cheapest_clear(cands, into, reps);
    if (cur_.max_bridges_per_portal > 0) kept = cap_per_portal(std::move(kept), cur_.max_bridges_per_portal);
    std::vector<Bridge> found;
    for (Kept& k : kept) {
      ++reps[static_cast<size_t>(k.report)].bridges;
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

  Floor& floor_;
  const PlacedProp& prop_;
  const JointClearance& body_;
  PoseDistance pose_;
  const int F_;
  const double clear2_;
  ConnectParams cur_;
  std::vector<float> pose_memo_;  // per frame: pose distance to the current portal's, -1 not yet
  std::vector<std::int32_t> best_of_, touched_;  // per connection: its candidate for this (portal, cell), -1 none
  std::vector<double> arcs_;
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
    const Connection& cn = tile.connections[static_cast<size_t>(rec.conn)];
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

}  // namespace

void find_bridges(Floor& floor, const PlacedProp& prop, const JointClearance& body, const FramePositions& table,
                  const ConnectParams& params, const std::string& who, PropLinks& out) {
  BridgeSearch search(floor, prop, body, table, params);
  ConnectReport& report = out.report;
  // Each direction at the given thresholds, then widened step by step
  // (ConnectParams::widen_*) until a bridge is found or the bounds are reached.
  for (bool into : {true, false}) {
    const int d = into ? 0 : 1;
    std::vector<Bridge> found;
    std::vector<PortalReport> reps;
    for (int step = 0; step <= params.widen_steps; ++step) {
      const ConnectParams cur = widened(params, step);
      found = search.direction(into, cur, reps);
      report.pose_threshold[d] = static_cast<float>(cur.pose_threshold);
      report.max_position_edit[d] = static_cast<float>(cur.max_position_edit);
      report.max_heading_edit[d] = static_cast<float>(cur.max_heading_edit);
      report.widen_steps[d] = step;
      if (!found.empty() || (into ? prop.entries : prop.exits).empty()) break;
    }
    for (Bridge& b : found) out.bridges.push_back(std::move(b));
    for (PortalReport& r : reps) report.portals.push_back(r);
  }
  explain_connect(report, params, who);
}

}  // namespace mp::props
