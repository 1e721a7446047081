#include "props/connect.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <tuple>

#include "common/error.h"
#include "motion/quat.h"
#include "props/connect_clearance.h"
#include "props/connect_index.h"
#include "props/connect_report.h"
#include "props/frame_positions.h"
#include "similarity/similarity.h"
#include "tiles/ground_path.h"

namespace mp::props {

namespace {

constexpr double kPi = 3.14159265358979323846;

std::string prop_name(const PropInstance& inst) {
  return "prop '" + (inst.name.empty() ? std::string("(unnamed)") : inst.name) + "'";
}

// A part's patch frame in the world: p -> (x, y) + R(yaw) p.
struct Frame2 {
  double x = 0, y = 0, c = 1, s = 0, yaw = 0;
  void to_world(double u, double v, double& X, double& Y) const {
    X = x + c * u - s * v;
    Y = y + s * u + c * v;
  }
  void to_local(double X, double Y, double& u, double& v) const {
    const double dx = X - x, dy = Y - y;
    u = c * dx + s * dy;
    v = -s * dx + c * dy;
  }
};

// One part's solid footprint, grown by the clearance when tested.
struct PlacedSolid {
  Frame2 frame;
  double x0, y0, x1, y1;  // patch frame [m]
  // World axis-aligned bounds grown by g.
  void bounds(double g, double& lx, double& ly, double& hx, double& hy) const {
    lx = ly = 1e300;
    hx = hy = -1e300;
    for (double u : {x0 - g, x1 + g})
      for (double v : {y0 - g, y1 + g}) {
        double X, Y;
        frame.to_world(u, v, X, Y);
        lx = std::min(lx, X);
        hx = std::max(hx, X);
        ly = std::min(ly, Y);
        hy = std::max(hy, Y);
      }
  }
  double distance2(double X, double Y) const {
    double u, v;
    frame.to_local(X, Y, u, v);
    const double du = std::max({x0 - u, 0.0, u - x1}), dv = std::max({y0 - v, 0.0, v - y1});
    return du * du + dv * dv;
  }
};

// A patch portal on an outer face, in the world.
struct WorldPortal {
  int part = -1, index = -1;
  double x = 0, y = 0, heading = 0;
  int pose_frame = -1;
};

// Similarity.h's joint-rotation distance between two LibraryMotion frames
// (local rotations below the pelvis; the pelvis' orientation in its ground
// frame with any remaining heading twist removed).
class PoseDistance {
 public:
  PoseDistance(const LibraryMotion& m, const std::vector<double>& weights, ConnectParams::PoseMetric metric)
      : m_(&m), positions_(metric == ConnectParams::PoseMetric::Positions) {
    const Skeleton& sk = m.skeleton;
    const int J = sk.size();
    std::vector<double> w = weights.empty() ? default_joint_weights(sk) : weights;
    require(static_cast<int>(w.size()) == J, "connect: joint_weights has " + std::to_string(w.size()) +
                                                 " values, the library skeleton " + std::to_string(J) + " joints");
    pelvis_ = sk.pelvis();
    for (int j = pelvis_; j >= 0; j = sk.joints[static_cast<size_t>(j)].parent) chain_.push_back(j);
    std::reverse(chain_.begin(), chain_.end());
    std::vector<bool> above(static_cast<size_t>(J), false);
    for (int j : chain_)
      if (j != pelvis_) above[static_cast<size_t>(j)] = true;
    double sum = 0;
    for (int j = 0; j < J; ++j) {
      const double v = w[static_cast<size_t>(j)];
      require(std::isfinite(v) && v >= 0, "connect: joint weights must be finite and >= 0");
      if (v > 0 && !above[static_cast<size_t>(j)]) {
        joints_.push_back(j);
        weights_.push_back(v);
        sum += v;
      }
    }
    require(sum > 0, "connect: at least one joint weight at or below the pelvis must be > 0");
    weight_sum_ = sum;
  }

  // The frame the next distances are measured to.
  void prepare(int target) {
    target_ = target;
    if (positions_) {
      if (!table_) table_ = frame_positions(*m_);
      const float* p = table_->frame(target);
      pt_.resize(static_cast<size_t>(table_->joints));
      for (size_t j = 0; j < pt_.size(); ++j) pt_[j] = Vec3(p[3 * j], p[3 * j + 1], p[3 * j + 2]);
    } else {
      rt_.resize(joints_.size());
      for (size_t k = 0; k < joints_.size(); ++k) rt_[k] = rotation(target, joints_[k]);
    }
  }
  // Distance of frame a to the prepared frame.
  double to_target(int a) const {
    if (a == target_) return 0;
    if (positions_) {
      // Joint positions of every frame, computed once per library motion
      // (frame_positions.h) and shared between calls.
      if (!table_) table_ = frame_positions(*m_);
      const float* pa = table_->frame(a);
      double d2 = 0;
      for (size_t k = 0; k < joints_.size(); ++k) {
        const size_t j = static_cast<size_t>(joints_[k]);
        const Vec3 d(pa[3 * j] - pt_[j].x(), pa[3 * j + 1] - pt_[j].y(), pa[3 * j + 2] - pt_[j].z());
        d2 += weights_[k] * d.squaredNorm();
      }
      return std::sqrt(d2 / weight_sum_);
    }
    double d2 = 0;
    for (size_t k = 0; k < joints_.size(); ++k) {
      const Quat r = rotation(a, joints_[k]).conjugate() * rt_[k];
      const double angle = 2.0 * std::atan2(r.vec().norm(), std::abs(r.w()));
      d2 += weights_[k] * angle * angle;
    }
    return std::sqrt(d2);
  }

  double operator()(int a, int b) const {
    if (a == b) return 0;
    if (positions_) return position_distance(a, b);
    double d2 = 0;
    for (size_t k = 0; k < joints_.size(); ++k) {
      const int j = joints_[k];
      const Quat qa = rotation(a, j), qb = rotation(b, j);
      const Quat r = qa.conjugate() * qb;
      const double angle = 2.0 * std::atan2(r.vec().norm(), std::abs(r.w()));
      d2 += weights_[k] * angle * angle;
    }
    return std::sqrt(d2);
  }

 private:
  Quat local(int f, int j) const {
    const float* q = m_->rotations.data() + (static_cast<size_t>(f) * static_cast<size_t>(m_->skeleton.size()) +
                                             static_cast<size_t>(j)) * 4;
    return Quat(q[0], q[1], q[2], q[3]).normalized();
  }
  Quat rotation(int f, int j) const {
    if (j != pelvis_) return local(f, j);
    Quat r = Quat::Identity();
    for (int c : chain_) r = r * local(f, c);
    Quat t(r.w(), 0.0, 0.0, r.z());
    const double n = t.norm();
    t = n > 1e-12 ? Quat(t.w() / n, 0.0, 0.0, t.z() / n) : Quat::Identity();
    return (t.conjugate() * r).normalized();
  }
  // Joint positions of frame f in the pelvis ground frame (forward
  // kinematics from the root offset with the rest offsets).
  void positions(int f, std::vector<Vec3>& out) const {
    const Skeleton& sk = m_->skeleton;
    const size_t J = static_cast<size_t>(sk.size());
    out.resize(J);
    rot_.resize(J);
    for (size_t j = 0; j < J; ++j) {
      const int parent = sk.joints[j].parent;
      if (parent < 0) {
        const float* o = m_->root_offsets.data() + static_cast<size_t>(f) * 3;
        out[j] = Vec3(o[0], o[1], o[2]);
        rot_[j] = local(f, static_cast<int>(j));
      } else {
        const size_t p = static_cast<size_t>(parent);
        out[j] = out[p] + rot_[p] * sk.joints[j].offset;
        rot_[j] = rot_[p] * local(f, static_cast<int>(j));
      }
    }
  }
  double position_distance(int a, int b) const {
    positions(a, pa_);
    positions(b, pb_);
    double d2 = 0, wsum = 0;
    for (size_t k = 0; k < joints_.size(); ++k) {
      const size_t j = static_cast<size_t>(joints_[k]);
      d2 += weights_[k] * (pa_[j] - pb_[j]).squaredNorm();
      wsum += weights_[k];
    }
    return std::sqrt(d2 / wsum);
  }
  const LibraryMotion* m_;
  bool positions_ = false;
  mutable std::vector<Vec3> pa_, pb_;
  mutable std::shared_ptr<const FramePositions> table_;
  double weight_sum_ = 0;
  std::vector<Vec3> pt_;
  std::vector<Quat> rt_;
  int target_ = -1;
  mutable std::vector<Quat> rot_;
  int pelvis_ = 0;
  std::vector<int> chain_;
  std::vector<int> joints_;
  std::vector<double> weights_;
};

// Connections of a tile usable in a cell with open-side mask m (World's rule).
std::vector<char> usable_connections(const Patch& p, int m) {
  auto bit = [](Side s) { return s == Side::Face ? 0 : 1 << static_cast<int>(s); };
  const int E = static_cast<int>(p.entries.size()), X = static_cast<int>(p.exits.size());
  std::vector<char> ok(p.connections.size(), 0);
  for (size_t k = 0; k < p.connections.size(); ++k) {
    const Connection& cn = p.connections[k];
    if (!((cn.valid_masks >> m) & 1)) continue;
    if (cn.entry < 0 || cn.entry >= E || cn.exit < 0 || cn.exit >= X || cn.sample_count <= 0) continue;
    const Portal& x = p.exits[static_cast<size_t>(cn.exit)];
    if (x.partner < 0 || x.partner >= E) continue;
    if (!(bit(x.side) & m) || !(bit(p.entries[static_cast<size_t>(cn.entry)].side) & m)) continue;
    ok[k] = 1;
  }
  return ok;
}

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

}  // namespace

void validate_connect_params(const ConnectParams& p) {
  auto nonneg = [](double v) { return std::isfinite(v) && v >= 0; };
  require(nonneg(p.max_position_edit) && nonneg(p.position_edit_per_metre) && nonneg(p.max_heading_edit) &&
              nonneg(p.heading_edit_per_metre),
          "connect: edit tolerances must be finite and >= 0");
  require(std::isfinite(p.pose_threshold) && p.pose_threshold > 0, "connect: pose_threshold must be > 0");
  require(nonneg(p.clearance), "connect: clearance must be finite and >= 0");
  require(nonneg(p.min_length), "connect: min_length must be finite and >= 0");
  require(nonneg(p.joint_clearance), "connect: joint_clearance must be finite and >= 0");
  require(p.widen_steps >= 0 && p.widen_steps <= 100, "connect: widen_steps must be in [0, 100], got " +
                                                           std::to_string(p.widen_steps));
  require(std::isfinite(p.widen_pose_factor) && p.widen_pose_factor >= 1 && std::isfinite(p.widen_edit_factor) &&
              p.widen_edit_factor >= 1,
          "connect: widen_pose_factor and widen_edit_factor must be finite and >= 1");
  require(p.max_bridges_per_portal >= 0, "connect: max_bridges_per_portal must be >= 0");
}

void clear_connect_cache() {
  clear_tile_index_cache();
  clear_frame_positions_cache();
}

std::vector<PlacedPart> place_parts(const Library& lib, const PropInstance& inst) {
  const std::string who = prop_name(inst);
  const int n = static_cast<int>(lib.patches.size());
  require(inst.patch >= 0 && inst.patch < n,
          who + ": patch index " + std::to_string(inst.patch) + " is not in the library (it has " + std::to_string(n) +
              " patches)");
  require(std::isfinite(inst.x) && std::isfinite(inst.y) && std::isfinite(inst.yaw),
          who + ": position and yaw must be finite");
  require(inst.periods >= 0, who + ": periods must be >= 0, got " + std::to_string(inst.periods));
  require(inst.capacity >= 0, who + ": capacity must be >= 0 (0 = unlimited), got " + std::to_string(inst.capacity));
  require(std::isfinite(inst.use_probability) && inst.use_probability >= 0 && inst.use_probability <= 1,
          who + ": use_probability must be in [0, 1]");
  const Patch& first = lib.patches[static_cast<size_t>(inst.patch)];
  const std::string pname = "patch " + std::to_string(inst.patch) + " '" + first.name + "'";
  std::vector<int> patches;
  if (first.kind == PatchKind::Prop) {
    require(inst.periods == 0, who + ": " + pname + " is a single prop, not a row: periods must be 0, got " +
                                   std::to_string(inst.periods));
    patches.push_back(inst.patch);
  } else if (first.kind == PatchKind::ExtensibleEnd) {
    const bool row = inst.patch + 2 < n && lib.patches[static_cast<size_t>(inst.patch) + 1].kind == PatchKind::ExtensibleMiddle &&
                     lib.patches[static_cast<size_t>(inst.patch) + 2].kind == PatchKind::ExtensibleEnd;
    if (!row) {
      const bool upper = inst.patch >= 2 && lib.patches[static_cast<size_t>(inst.patch) - 1].kind == PatchKind::ExtensibleMiddle;
      fail(who + ": " + pname +
           (upper ? " is the upper end of a row: place the row by its lower end (patch " +
                        std::to_string(inst.patch - 2) + ")"
                  : " is a row end but is not followed by the row's middle and upper end in the library"));
    }
    patches.push_back(inst.patch);
    for (int i = 0; i < inst.periods; ++i) patches.push_back(inst.patch + 1);
    patches.push_back(inst.patch + 2);
  } else {
    fail(who + ": " + pname + " is a " +
         (first.kind == PatchKind::Tile ? std::string("floor tile")
                                        : first.kind == PatchKind::ExtensibleMiddle ? std::string("row middle")
                                                                                    : std::string("transition")) +
         ", not a prop patch or a row's lower end");
  }
  require(lib.motion.skeleton.size() > 0 && lib.motion.frame_count() > 0,
          who + ": the library has no motion (skeleton and frames) to measure poses with");
  const int F = lib.motion.frame_count();
  for (int pi : {patches.front(), patches.size() > 1 ? patches[1] : patches.front(), patches.back()}) {
    const Patch& p = lib.patches[static_cast<size_t>(pi)];
    require(p.size_x > 0 && p.size_y > 0, who + ": patch '" + p.name + "' has no size");
    for (const auto* list : {&p.entries, &p.exits})
      for (const Portal& q : *list)
        require(q.pose_frame >= 0 && q.pose_frame < F,
                who + ": patch '" + p.name + "' has a portal pose frame " + std::to_string(q.pose_frame) +
                    " outside the library motion's " + std::to_string(F) +
                    " frames (a patch built for another skeleton or library: merge it into this library first)");
  }
  const double c = std::cos(inst.yaw), s = std::sin(inst.yaw);
  std::vector<PlacedPart> parts;
  double along = 0;
  for (size_t i = 0; i < patches.size(); ++i) {
    const Patch& p = lib.patches[static_cast<size_t>(patches[i])];
    // Centre of this part, then its min corner.
    const double cx = inst.x + along * c, cy = inst.y + along * s;
    const double hx = 0.5 * p.size_x, hy = 0.5 * p.size_y;
    PlacedPart part;
    part.patch = patches[i];
    part.x = cx - (c * hx - s * hy);
    part.y = cy - (s * hx + c * hy);
    part.yaw = inst.yaw;
    parts.push_back(part);
    if (i + 1 < patches.size()) along += 0.5 * p.size_x + 0.5 * lib.patches[static_cast<size_t>(patches[i + 1])].size_x;
  }
  return parts;
}

std::vector<int> cell_masks(const Layout& l) {
  const int n = static_cast<int>(l.cells.size());
  std::vector<int> m(static_cast<size_t>(n), 0);
  for (int c = 0; c < n; ++c) {
    if (l.cells[static_cast<size_t>(c)].type == CellType::Empty) continue;
    for (int s = 0; s < 4; ++s) {
      const int nb = l.neighbour(c, static_cast<Side>(s));
      if (nb >= 0 && l.cells[static_cast<size_t>(nb)].type != CellType::Empty &&
          l.cells[static_cast<size_t>(nb)].patch == l.cells[static_cast<size_t>(c)].patch)
        m[static_cast<size_t>(c)] |= 1 << s;
    }
  }
  return m;
}

PropLinks connect_prop(const Library& lib, const Layout& layout, const PropInstance& inst,
                       const ConnectParams& params) {
  validate_connect_params(params);
  layout.validate(lib);
  const std::string who = prop_name(inst);
  PropLinks out;
  out.parts = place_parts(lib, inst);

  // Cell size and which cells hold a tile.
  double size = layout.cell_size;
  for (const Cell& cell : layout.cells)
    if (cell.type != CellType::Empty) {
      size = lib.patches[static_cast<size_t>(cell.patch)].size_x;
      break;
    }
  auto cell_at = [&](double X, double Y) {
    const int i = static_cast<int>(std::floor((X - layout.origin_x) / size));
    const int j = static_cast<int>(std::floor((Y - layout.origin_y) / size));
    return layout.inside(i, j) ? layout.index(i, j) : -1;
  };
  auto present = [&](int c) { return c >= 0 && layout.cells[static_cast<size_t>(c)].type != CellType::Empty; };

  // Parts in the world: frames, solids, outer portals; each part on the floor.
  std::vector<Frame2> frames;
  std::vector<PlacedSolid> solids;  // one per box of every part's solid_boxes()
  std::vector<PlacedBox> boxes;      // the same boxes in 3D, for the joints
  std::vector<WorldPortal> entries, exits;
  const int last = static_cast<int>(out.parts.size()) - 1;
  const bool row = lib.patches[static_cast<size_t>(inst.patch)].kind == PatchKind::ExtensibleEnd;
  for (int pi = 0; pi <= last; ++pi) {
    const PlacedPart& part = out.parts[static_cast<size_t>(pi)];
    const Patch& p = lib.patches[static_cast<size_t>(part.patch)];
    Frame2 f{part.x, part.y, std::cos(part.yaw), std::sin(part.yaw), part.yaw};
    frames.push_back(f);
    double cx, cy;
    f.to_world(0.5 * p.size_x, 0.5 * p.size_y, cx, cy);
    require(present(cell_at(cx, cy)),
            who + ": " + (last > 0 ? "part " + std::to_string(pi) + " ('" + p.name + "') " : std::string()) +
                "centred at (" + std::to_string(cx) + ", " + std::to_string(cy) +
                ") is off the floor (no tile there in the layout)");
    for (const Patch::Solid& b : solid_boxes(p)) {
      solids.push_back({f, b.min_x, b.min_y, b.max_x, b.max_y});
      boxes.push_back({f.x, f.y, f.c, f.s, b});
    }
    // Outer faces: all of a single prop; the row's joins (face 1 of a part
    // followed by another, face 3 of a part preceded by one) are inner.
    auto outer = [&](const Portal& q) {
      if (!row) return true;
      const int face = q.side == Side::Face ? q.face : static_cast<int>(q.side);
      if (face == 1 && pi < last) return false;
      if (face == 3 && pi > 0) return false;
      return true;
    };
    auto add = [&](const std::vector<Portal>& list, std::vector<WorldPortal>& to) {
      for (size_t i = 0; i < list.size(); ++i) {
        const Portal& q = list[i];
        if (!outer(q)) continue;
        WorldPortal w;
        w.part = pi;
        w.index = static_cast<int>(i);
        f.to_world(q.x, q.y, w.x, w.y);
        w.heading = wrap_angle(q.heading + part.yaw);
        w.pose_frame = q.pose_frame;
        to.push_back(w);
      }
    };
    add(p.entries, entries);
    add(p.exits, exits);
  }

  const std::vector<int> masks = cell_masks(layout);
  TileIndexCache indexes(lib);
  std::map<std::pair<int, int>, std::vector<char>> usable_cache;
  auto usable = [&](int cell) -> const std::vector<char>& {
    const int patch = layout.cells[static_cast<size_t>(cell)].patch;
    const int m = masks[static_cast<size_t>(cell)];
    auto key = std::make_pair(patch, m);
    auto it = usable_cache.find(key);
    if (it == usable_cache.end())
      it = usable_cache.emplace(key, usable_connections(lib.patches[static_cast<size_t>(patch)], m)).first;
    return it->second;
  };
  const double clear2 = params.clearance * params.clearance;
  const int F = lib.motion.frame_count();
  // The whole body against the solids: a tile sample farther from a
  // footprint than its frame's joint reach + joint_clearance cannot touch it.
  const JointClearance body(lib.motion, boxes, params.joint_clearance);
  const double joint_reach = body.max_reach() + params.joint_clearance * std::sqrt(2.0);
  const double reach_all = std::max(params.clearance, joint_reach);

  // ---- blocked tile connections --------------------------------------------
  // Cell by cell (in index order, so the output comes sorted), every solid
  // whose grown bounds meet the cell marks the connections it blocks: a
  // root sample within `clearance` of its footprint, or a frame with a
  // joint within `joint_clearance` of any box.
  {
    struct Bounds {
      double lx, ly, hx, hy;
    };
    std::vector<Bounds> bounds(solids.size());
    std::vector<char> near(layout.cells.size(), 0);
    for (size_t k = 0; k < solids.size(); ++k) {
      Bounds& b = bounds[k];
      solids[k].bounds(reach_all, b.lx, b.ly, b.hx, b.hy);
      const double stray = TileIndex::kMargin;
      const int i0 = std::max(0, static_cast<int>(std::floor((b.lx - stray - layout.origin_x) / size)));
      const int i1 = std::min(layout.width - 1, static_cast<int>(std::floor((b.hx + stray - layout.origin_x) / size)));
      const int j0 = std::max(0, static_cast<int>(std::floor((b.ly - stray - layout.origin_y) / size)));
      const int j1 = std::min(layout.height - 1, static_cast<int>(std::floor((b.hy + stray - layout.origin_y) / size)));
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) near[static_cast<size_t>(layout.index(i, j))] = 1;
    }
    std::vector<char> hit;
    const double half = 0.5 * TileIndex::kBin;
    for (int cell = 0; cell < static_cast<int>(layout.cells.size()); ++cell) {
      if (!near[static_cast<size_t>(cell)] || !present(cell)) continue;
      const int patch = layout.cells[static_cast<size_t>(cell)].patch;
      const Patch& tile = lib.patches[static_cast<size_t>(patch)];
      const TileIndex& ix = indexes.get(patch);
      const double ox = layout.origin_x + (cell % layout.width) * size, oy = layout.origin_y + (cell / layout.width) * size;
      hit.assign(tile.connections.size(), 0);
      // The farthest joint reach of the frames this tile plays (walk frames
      // reach less than the prop's own climbing frames).
      double tile_reach = 0;
      for (std::int32_t f : ix.frames()) {
        if (f >= F) fail("connect: tile '" + tile.name + "' sample frame " + std::to_string(f) +
                         " outside the library motion");
        if (f >= 0) tile_reach = std::max(tile_reach, body.reach(f));
      }
      // (A joint inside a box grown by joint_clearance is at most
      // joint_clearance * sqrt(2) from its footprint: at a corner.)
      const double grown = params.joint_clearance * std::sqrt(2.0);
      const double tile_joint_reach = tile_reach + grown;
      // Pass 0: the pelvis path (cheap, blocks most); pass 1: the joints of
      // the connections still open that pass within joint reach.
      for (int pass = 0; pass < 2; ++pass)
        for (size_t k = 0; k < solids.size(); ++k) {
          const PlacedSolid& sol = solids[k];
          const double grow = pass == 0 ? params.clearance : tile_joint_reach;
          if (pass == 1 && body.empty()) break;
          Bounds b;
          sol.bounds(grow, b.lx, b.ly, b.hx, b.hy);
          const double far = grow + half * std::sqrt(2.0);
          // Per bin: wholly inside the grown solid (convex, so its four
          // corners inside suffice) -> every sample blocks; wholly outside
          // (centre farther than the growth + half diagonal) -> none; else test.
          ix.for_each_bin(b.lx - ox, b.ly - oy, b.hx - ox, b.hy - oy, [&](const TileIndex::Bin& bin) {
            if (!bin.border) {
              const double cx = ox + bin.x0 + half, cy = oy + bin.y0 + half;
              if (sol.distance2(cx, cy) > far * far) return;
              if (pass == 0 && sol.distance2(cx - half, cy - half) <= clear2 &&
                  sol.distance2(cx + half, cy - half) <= clear2 && sol.distance2(cx - half, cy + half) <= clear2 &&
                  sol.distance2(cx + half, cy + half) <= clear2) {
                for (std::int32_t i2 = 0; i2 < bin.conn_count; ++i2) hit[static_cast<size_t>(bin.conns[i2])] = 1;
                return;
              }
            }
            if (pass == 1) {  // every connection of the bin already blocked: nothing to test
              bool open = false;
              for (std::int32_t i2 = 0; i2 < bin.conn_count && !open; ++i2) open = !hit[static_cast<size_t>(bin.conns[i2])];
              if (!open) return;
            }
            for (std::int32_t i2 = 0; i2 < bin.count; ++i2) {
              const TileIndex::Rec& rec = bin.recs[i2];
              char& h = hit[static_cast<size_t>(rec.conn)];
              if (h) continue;
              const double X = ox + bin.xy[2 * i2], Y = oy + bin.xy[2 * i2 + 1];
              const double d2 = sol.distance2(X, Y);
              if (pass == 0) {
                if (d2 <= clear2) h = 1;
                continue;
              }
              if (d2 > tile_joint_reach * tile_joint_reach) continue;
              if (rec.frame < 0 || rec.frame >= F)  // (the message only built on failure: this runs per sample)
                fail("connect: tile '" + tile.name + "' sample frame " + std::to_string(rec.frame) +
                     " outside the library motion");
              const double rr = body.reach(rec.frame) + grown;
              if (d2 <= rr * rr && !body.clear(rec.frame, X, Y, rec.yaw)) h = 1;
            }
          });
        }
      for (size_t k = 0; k < hit.size(); ++k)
        if (hit[k]) {
          out.blocked_cell.push_back(cell);
          out.blocked_conn.push_back(static_cast<std::int32_t>(k));
        }
    }
  }

  // ---- bridge candidates ---------------------------------------------------
  PoseDistance pose(lib.motion, params.joint_weights, params.pose_metric);
  // The thresholds of the current search (params, or widened: see below).
  ConnectParams cur = params;
  auto tolerances = [&](double arc, double& tp, double& th) {
    tp = std::min(cur.max_position_edit, cur.position_edit_per_metre * arc);
    th = std::min(cur.max_heading_edit, cur.heading_edit_per_metre * arc);
  };
  auto search = [&](const std::vector<WorldPortal>& portals, bool into, std::vector<Candidate>& cands,
                    std::vector<PortalReport>& reps) {
    const double r = cur.max_position_edit;
    std::vector<float> pose_memo;
    std::vector<std::int32_t> best_of, touched;  // per connection: its candidate for this (portal, cell), -1 none
    for (size_t pi = 0; pi < portals.size(); ++pi) {
      const WorldPortal& q = portals[pi];
      PortalReport& rep = reps[pi];
      pose_memo.assign(static_cast<size_t>(F), -1.0f);  // pose distance of each frame to this portal's
      pose.prepare(q.pose_frame);
      // Cells whose samples can lie within reach of the portal.
      const double g = r + TileIndex::kMargin;
      const int i0 = std::max(0, static_cast<int>(std::floor((q.x - g - layout.origin_x) / size)));
      const int i1 = std::min(layout.width - 1, static_cast<int>(std::floor((q.x + g - layout.origin_x) / size)));
      const int j0 = std::max(0, static_cast<int>(std::floor((q.y - g - layout.origin_y) / size)));
      const int j1 = std::min(layout.height - 1, static_cast<int>(std::floor((q.y + g - layout.origin_y) / size)));
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) {
          const int cell = layout.index(i, j);
          if (!present(cell) || masks[static_cast<size_t>(cell)] == 0) continue;
          const int patch = layout.cells[static_cast<size_t>(cell)].patch;
          const Patch& tile = lib.patches[static_cast<size_t>(patch)];
          const TileIndex& ix = indexes.get(patch);
          const std::vector<char>& ok = usable(cell);
          if (best_of.size() < tile.connections.size()) best_of.resize(tile.connections.size(), -1);
          const double ox = layout.origin_x + i * size, oy = layout.origin_y + j * size;
          const double lx = q.x - ox, ly = q.y - oy;
          ix.for_each_near(lx, ly, r, q.heading, cur.max_heading_edit, [&](const TileIndex::Rec& rec, double d2) {
            if (!ok[static_cast<size_t>(rec.conn)]) return;
            const double d = std::sqrt(d2);
            const double dyaw = wrap_angle(q.heading - rec.yaw);
            if (std::abs(dyaw) > cur.max_heading_edit) return;
            const double arc = into ? rec.arc : ix.arc_to_end(rec);
            if (arc < cur.min_length) return;
            double tp, th;
            tolerances(arc, tp, th);
            if (d > tp || std::abs(dyaw) > th) return;
            const RootSample& rs = tile.samples[static_cast<size_t>(rec.sample)];
            if (rs.frame < 0 || rs.frame >= F)
              fail("connect: tile '" + tile.name + "' sample frame " + std::to_string(rs.frame) +
                   " outside the library motion");
            float& memo = pose_memo[static_cast<size_t>(rs.frame)];
            if (memo < 0) memo = static_cast<float>(pose.to_target(rs.frame));
            const double pd = memo;
            ++rep.near_samples;
            if (rep.closest_pose < 0 || pd < rep.closest_pose) rep.closest_pose = static_cast<float>(pd);
            if (pd >= cur.pose_threshold) return;
            ++rep.pose_matches;
            const double cost = (tp > 0 ? d / tp : 0) + (th > 0 ? std::abs(dyaw) / th : 0) + pd / cur.pose_threshold;
            // One cut per connection and portal: the cheapest of its samples
            // near the portal (neighbouring cuts of one connection differ by
            // a few centimetres; keeping them all only multiplies the work).
            std::int32_t& slot = best_of[static_cast<size_t>(rec.conn)];
            if (slot >= 0) {
              if (cands[static_cast<size_t>(slot)].cost <= cost) return;
            } else {
              slot = static_cast<std::int32_t>(cands.size());
              touched.push_back(rec.conn);
              cands.emplace_back();
            }
            Candidate& c = cands[static_cast<size_t>(slot)];
            c.cell = cell;
            c.part = q.part;
            c.portal = q.index;
            c.report = static_cast<int>(pi);
            c.group = into ? tile.connections[static_cast<size_t>(rec.conn)].entry : tile.connections[static_cast<size_t>(rec.conn)].exit;
            c.cost = cost;
            c.conn = rec.conn;
            c.sample = rec.sample;
            c.dx = lx - rs.x;
            c.dy = ly - rs.y;
            c.dyaw = dyaw;
            c.arc = arc;
            c.pose = pd;
          });
          for (std::int32_t k : touched) best_of[static_cast<size_t>(k)] = -1;
          touched.clear();
        }
    }
  };

  // Edited world samples of a candidate; false when the pelvis path comes
  // within `clearance` of a solid or a joint within `joint_clearance` of a box.
  std::vector<double> arcs;
  auto make_bridge = [&](const Candidate& c, bool into, Bridge& b) {
    const int i = c.cell % layout.width, j = c.cell / layout.width;
    const double ox = layout.origin_x + i * size, oy = layout.origin_y + j * size;
    const int patch = layout.cells[static_cast<size_t>(c.cell)].patch;
    const Patch& tile = lib.patches[static_cast<size_t>(patch)];
    const Connection& cn = tile.connections[static_cast<size_t>(c.conn)];
    const int first = into ? cn.first_sample : c.sample;
    const int end = into ? c.sample : cn.first_sample + cn.sample_count;
    // Arc length of every played sample from the tile end (in: from the
    // first sample; out: to the last), and of the cut: the edit's weights.
    arcs.assign(static_cast<size_t>(end - first) + 1, 0.0);
    auto step = [&](int s) {
      const RootSample& a = tile.samples[static_cast<size_t>(s)];
      const RootSample& z = tile.samples[static_cast<size_t>(s) + 1];
      const double dx = z.x - a.x, dy = z.y - a.y;
      return std::sqrt(dx * dx + dy * dy);
    };
    double full;
    if (into) {
      for (int s = first + 1; s <= end; ++s) arcs[static_cast<size_t>(s - first)] = arcs[static_cast<size_t>(s - first - 1)] + step(s - 1);
      full = arcs[static_cast<size_t>(end - first)];
    } else {
      for (int s = end - 2; s >= first; --s) arcs[static_cast<size_t>(s - first)] = arcs[static_cast<size_t>(s - first + 1)] + step(s);
      full = arcs[0];
    }
    b.samples.clear();
    b.samples.reserve(static_cast<size_t>(end - first));
    for (int s = first; s < end; ++s) {
      const double w = full > 0 ? arcs[static_cast<size_t>(s - first)] / full : 1.0;
      const RootSample& rs = tile.samples[static_cast<size_t>(s)];
      RootSample o;
      o.frame = rs.frame;
      const double X = ox + rs.x + c.dx * w, Y = oy + rs.y + c.dy * w;
      for (const PlacedSolid& sol : solids)
        if (sol.distance2(X, Y) < clear2) return false;
      const double yaw = wrap_angle(rs.yaw + c.dyaw * w);
      o.x = static_cast<float>(X);
      o.y = static_cast<float>(Y);
      o.yaw = static_cast<float>(yaw);
      b.samples.push_back(o);
    }
    // The whole body, from the patch end (where the prop is near and a
    // rejected candidate fails soonest) to the tile end.
    const int n = static_cast<int>(b.samples.size());
    for (int k = 0; k < n; ++k) {
      const RootSample& o = b.samples[static_cast<size_t>(into ? n - 1 - k : k)];
      if (!body.clear(o.frame, o.x, o.y, o.yaw)) return false;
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
  };

  // The bridges of one direction at the current thresholds.
  auto find_bridges = [&](bool into, std::vector<PortalReport>& reps) {
    const std::vector<WorldPortal>& portals = into ? entries : exits;
    reps.assign(portals.size(), PortalReport{});
    for (size_t k = 0; k < portals.size(); ++k) {
      reps[k].into_patch = into;
      reps[k].part = portals[k].part;
      reps[k].portal = portals[k].index;
      reps[k].x = static_cast<float>(portals[k].x);
      reps[k].y = static_cast<float>(portals[k].y);
    }
    std::vector<Candidate> cands;
    search(portals, into, cands, reps);
    std::sort(cands.begin(), cands.end());
    struct Kept {
      double cost;
      int report;
      Bridge bridge;
    };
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
    if (cur.max_bridges_per_portal > 0) {
      std::stable_sort(kept.begin(), kept.end(), [](const Kept& x, const Kept& y) {
        return std::tie(x.bridge.part, x.bridge.portal, x.cost) < std::tie(y.bridge.part, y.bridge.portal, y.cost);
      });
      std::vector<Kept> capped;
      int count = 0;
      for (size_t k = 0; k < kept.size(); ++k) {
        const bool same = k > 0 && kept[k - 1].bridge.part == kept[k].bridge.part &&
                          kept[k - 1].bridge.portal == kept[k].bridge.portal;
        count = same ? count + 1 : 1;
        if (count <= cur.max_bridges_per_portal) capped.push_back(std::move(kept[k]));
      }
      kept = std::move(capped);
    }
    std::vector<Bridge> found;
    for (Kept& k : kept) {
      ++reps[static_cast<size_t>(k.report)].bridges;
      found.push_back(std::move(k.bridge));
    }
    return found;
  };

  // Each direction at the given thresholds, then widened step by step
  // (ConnectParams::widen_*) until a bridge is found or the bounds are reached.
  ConnectReport& report = out.report;
  for (bool into : {true, false}) {
    const int d = into ? 0 : 1;
    std::vector<Bridge> found;
    std::vector<PortalReport> reps;
    for (int step = 0; step <= params.widen_steps; ++step) {
      cur = widened(params, step);
      found = find_bridges(into, reps);
      report.pose_threshold[d] = static_cast<float>(cur.pose_threshold);
      report.max_position_edit[d] = static_cast<float>(cur.max_position_edit);
      report.max_heading_edit[d] = static_cast<float>(cur.max_heading_edit);
      report.widen_steps[d] = step;
      if (!found.empty() || (into ? entries : exits).empty()) break;
    }
    for (Bridge& b : found) out.bridges.push_back(std::move(b));
    for (PortalReport& r : reps) report.portals.push_back(r);
  }
  explain_connect(report, params, who);
  return out;
}

}  // namespace mp::props
