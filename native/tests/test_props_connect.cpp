// connect_prop (native/props/connect.h) on a hand-made straight-walk tile and
// a tiny prop patch: bridge ends land exactly on the portals after the edit,
// edits stay within the linear-edit tolerance, no bridge sample comes near
// the solid, the blocked set equals a brute-force check, rows connect only
// through their outer faces, bad instances fail naming the problem.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>
#include <cstddef>

#include "check.h"
#include "common/error.h"
#include "library/library_file.h"
#include "motion/quat.h"
#include "props/connect.h"
#include "props/connect_cache.h"
#include "props/connect_clearance.h"
#include "props/connect_index.h"
#include "props/connect_report.h"
#include "props/frame_positions.h"
#include "props/pose_distance.h"
#include "props/reach_classes.h"
#include "stick_figure.h"

using namespace mp;
namespace pp = mp::props;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kFrames = 64, kPeriod = 32;

double wrap(double a) { return std::remainder(a, 2 * kPi); }

// The stick figure (stick_figure.h) with a looping 32-frame gait.
LibraryMotion gait_motion() { return mp_test::stick_figure_gait(kFrames, kPeriod, 1, 0.0); }

// Straight walks across a 1.6 m tile: entries at 0.4, 0.8, 1.2 on every side,
// the connection to the opposite side in 4 copies starting at gait frames
// 0, 8, 16, 24; one sample every 5 cm.
Patch straight_tile() {
  Patch p;
  p.name = "straight";
  p.kind = PatchKind::Tile;
  p.motion_type = "walk";
  p.size_x = p.size_y = 1.6f;
  p.complete_masks = 0xFFFE;
  const float at[3] = {0.4f, 0.8f, 1.2f};
  const float inward[4] = {static_cast<float>(kPi / 2), static_cast<float>(kPi), static_cast<float>(-kPi / 2), 0.f};
  auto place = [&](int s, float a, float& x, float& y) {
    switch (s) {
      case 0: x = a; y = 0; break;
      case 1: x = 1.6f; y = a; break;
      case 2: x = 1.6f - a; y = 1.6f; break;
      default: x = 0; y = 1.6f - a; break;
    }
  };
  for (int s = 0; s < 4; ++s)
    for (int a = 0; a < 3; ++a) {
      Portal e;
      e.side = static_cast<Side>(s);
      place(s, at[a], e.x, e.y);
      e.heading = inward[s];
      e.pose_frame = 0;
      p.entries.push_back(e);
    }
  for (int s = 0; s < 4; ++s)
    for (int a = 0; a < 3; ++a) {
      Portal x;
      x.side = static_cast<Side>(s);
      place(s, at[a], x.x, x.y);
      x.heading = static_cast<float>(wrap(inward[s] + kPi));
      x.pose_frame = 0;
      x.partner = ((s + 2) % 4) * 3 + (2 - a);
      p.exits.push_back(x);
    }
  for (int e = 0; e < 12; ++e) {
    const int s = e / 3, a = e % 3;
    const int x = ((s + 2) % 4) * 3 + (2 - a);  // the exit straight across
    for (int copy = 0; copy < 4; ++copy) {
      Connection cn;
      cn.entry = e;
      cn.exit = x;
      cn.first_sample = static_cast<int>(p.samples.size());
      const Portal& en = p.entries[static_cast<size_t>(e)];
      for (int i = 0; i < 32; ++i) {
        RootSample r;
        r.frame = (copy * 8 + i) % kFrames;
        r.x = static_cast<float>(en.x + std::cos(en.heading) * 0.05 * i);
        r.y = static_cast<float>(en.y + std::sin(en.heading) * 0.05 * i);
        r.yaw = en.heading;
        p.samples.push_back(r);
      }
      cn.sample_count = 32;
      p.connections.push_back(cn);
    }
  }
  return p;
}

// A 1.0 x 0.6 m patch with a 0.3 x 0.2 m solid in the middle; entries and
// exits on faces 3 (west) and 1 (east) walking +X, one connection each way.
Patch tiny_prop(const char* name, PatchKind kind, int pose_in, int pose_out) {
  Patch p;
  p.name = name;
  p.kind = kind;
  p.motion_type = "hop";
  p.size_x = 1.0f;
  p.size_y = 0.6f;
  p.size_z = 0.5f;
  p.open_sides = 0;
  p.solid = {0.35f, 0.2f, 0.f, 0.65f, 0.4f, 0.5f};
  auto portal = [](int face, float x, float y, float heading, int frame, int partner) {
    Portal q;
    q.side = Side::Face;
    q.face = face;
    q.x = x;
    q.y = y;
    q.heading = heading;
    q.pose_frame = frame;
    q.partner = partner;
    return q;
  };
  p.entries.push_back(portal(3, 0.f, 0.3f, 0.f, pose_in, -1));
  p.entries.push_back(portal(1, 1.f, 0.3f, static_cast<float>(kPi), pose_in, -1));
  p.exits.push_back(portal(1, 1.f, 0.3f, 0.f, pose_out, 0));
  p.exits.push_back(portal(3, 0.f, 0.3f, static_cast<float>(kPi), pose_out, 1));
  for (int k = 0; k < 2; ++k) {
    Connection cn;
    cn.entry = k;
    cn.exit = k;
    cn.first_sample = static_cast<int>(p.samples.size());
    for (int i = 0; i < 20; ++i) {
      RootSample r;
      r.frame = (pose_in + i) % kFrames;
      r.x = k == 0 ? 0.05f * static_cast<float>(i) : 1.f - 0.05f * static_cast<float>(i);
      r.y = 0.3f;
      r.yaw = k == 0 ? 0.f : static_cast<float>(kPi);
      p.samples.push_back(r);
    }
    cn.sample_count = 20;
    p.connections.push_back(cn);
  }
  return p;
}

Library test_library() {
  Library lib;
  lib.motion = gait_motion();
  lib.patches.push_back(straight_tile());
  lib.patches.push_back(tiny_prop("hurdle", PatchKind::Prop, 8, 12));
  lib.patches.push_back(tiny_prop("row.lower", PatchKind::ExtensibleEnd, 8, 12));
  lib.patches.push_back(tiny_prop("row.middle", PatchKind::ExtensibleMiddle, 8, 12));
  lib.patches.push_back(tiny_prop("row.upper", PatchKind::ExtensibleEnd, 8, 12));
  return lib;
}

Layout test_layout(int w = 4, int h = 4) {
  Layout l;
  l.width = w;
  l.height = h;
  l.cell_size = 1.6;
  l.cells.assign(static_cast<size_t>(w * h), Cell{CellType::Walkable, 0});
  return l;
}

// Distance from a world point to a placed solid's footprint.
double solid_distance(const Patch& p, const PlacedPart& part, double X, double Y) {
  const double c = std::cos(part.yaw), s = std::sin(part.yaw);
  const double dx = X - part.x, dy = Y - part.y;
  const double u = c * dx + s * dy, v = -s * dx + c * dy;
  const double du = std::max({p.solid.min_x - u, 0.0, u - p.solid.max_x});
  const double dv = std::max({p.solid.min_y - v, 0.0, v - p.solid.max_y});
  return std::hypot(du, dv);
}

// World positions of every joint of LibraryMotion frame f played with its
// pelvis ground point at (X, Y) and heading yaw (forward kinematics written
// out here, apart from the library's table).
std::vector<Vec3> joints_world(const LibraryMotion& m, int f, double X, double Y, double yaw) {
  const Skeleton& sk = m.skeleton;
  const size_t J = static_cast<size_t>(sk.size());
  std::vector<Vec3> pos(J);
  std::vector<Quat> rot(J);
  for (size_t j = 0; j < J; ++j) {
    const float* q = &m.rotations[(static_cast<size_t>(f) * J + j) * 4];
    const Quat local = Quat(q[0], q[1], q[2], q[3]).normalized();
    const int parent = sk.joints[j].parent;
    if (parent < 0) {
      const float* o = &m.root_offsets[static_cast<size_t>(f) * 3];
      pos[j] = Vec3(o[0], o[1], o[2]);
      rot[j] = local;
    } else {
      pos[j] = pos[static_cast<size_t>(parent)] + rot[static_cast<size_t>(parent)] * sk.joints[j].offset;
      rot[j] = rot[static_cast<size_t>(parent)] * local;
    }
  }
  const double c = std::cos(yaw), s = std::sin(yaw);
  for (Vec3& p : pos) p = Vec3(X + c * p.x() - s * p.y(), Y + s * p.x() + c * p.y(), p.z());
  return pos;
}

// True when some joint of the placed frame is within g of a part's solid box.
bool joints_touch(const Library& lib, const std::vector<PlacedPart>& parts, int f, double X, double Y, double yaw,
                  double g) {
  for (const Vec3& p : joints_world(lib.motion, f, X, Y, yaw))
    for (const PlacedPart& part : parts)
      for (const Patch::Solid& b : solid_boxes(lib.patches[static_cast<size_t>(part.patch)])) {
        const double c = std::cos(part.yaw), s = std::sin(part.yaw);
        const double dx = p.x() - part.x, dy = p.y() - part.y;
        const double u = c * dx + s * dy, v = -s * dx + c * dy;
        if (u > b.min_x - g && u < b.max_x + g && v > b.min_y - g && v < b.max_y + g && p.z() > b.min_z - g &&
            p.z() < b.max_z + g)
          return true;
      }
  return false;
}

// No sample near any solid, no joint of any frame within joint_clearance of it.
void check_clear(const Library& lib, const PropLinks& L, const Bridge& b, const pp::ConnectParams& prm) {
  for (const RootSample& r : b.samples) {
    for (const PlacedPart& pt : L.parts)
      CHECK(solid_distance(lib.patches[static_cast<size_t>(pt.patch)], pt, r.x, r.y) >= prm.clearance - 1e-6);
    CHECK(!joints_touch(lib, L.parts, r.frame, r.x, r.y, r.yaw, prm.joint_clearance - 1e-5));
  }
}

void portal_world(const Portal& q, const PlacedPart& part, double& X, double& Y, double& H) {
  const double c = std::cos(part.yaw), s = std::sin(part.yaw);
  X = part.x + c * q.x - s * q.y;
  Y = part.y + s * q.x + c * q.y;
  H = q.heading + part.yaw;
}

// A bridge through the library's motion (Bridge::jump >= 0): the floor
// piece is the tile connection's prefix (out: suffix) bent onto the jump,
// the other piece tile samples moved rigidly onto the portal. Returns the
// floor piece's root arc length.
double check_motion_bridge(const Library& lib, const Layout& layout, const Bridge& b, const pp::ConnectParams& prm,
                           double QX, double QY, double QH) {
  const Patch& tile = lib.patches[0];
  const Connection& cn = tile.connections[static_cast<size_t>(b.tile_conn)];
  const Connection& vc = tile.connections[static_cast<size_t>(b.via_conn)];
  const int n = static_cast<int>(b.samples.size()), J = b.jump;
  CHECK(J > 0 && J < n);
  const int floor_n = b.into_patch ? J : n - J, via_n = n - floor_n;
  const int via0 = b.into_patch ? J : 0;  // first moved sample in the bridge
  // The moved piece: the tile's samples via_first.. (and the one after it) in order, one rigid motion.
  CHECK(b.via_first >= vc.first_sample && b.via_first + via_n < vc.first_sample + vc.sample_count + (b.into_patch ? 0 : 1));
  const RootSample& p0 = tile.samples[static_cast<size_t>(b.via_first)];
  const double turn = b.samples[static_cast<size_t>(via0)].yaw - p0.yaw, c = std::cos(turn), s = std::sin(turn);
  auto moved = [&](int t, double& X, double& Y, double& H) {
    const RootSample& r = tile.samples[static_cast<size_t>(t)];
    X = b.samples[static_cast<size_t>(via0)].x + c * (r.x - p0.x) - s * (r.y - p0.y);
    Y = b.samples[static_cast<size_t>(via0)].y + s * (r.x - p0.x) + c * (r.y - p0.y);
    H = r.yaw + turn;
  };
  for (int i = 0; i < via_n; ++i) {
    double X, Y, H;
    moved(b.via_first + i, X, Y, H);
    const RootSample& o = b.samples[static_cast<size_t>(via0 + i)];
    CHECK_NEAR(o.x, X, 2e-5);
    CHECK_NEAR(o.y, Y, 2e-5);
    CHECK_NEAR(wrap(o.yaw - H), 0.0, 2e-5);
    CHECK(o.frame == tile.samples[static_cast<size_t>(b.via_first + i)].frame);
  }
  // Into: the sample after the piece lands on the portal; out: its first sample is the portal.
  double X, Y, H;
  moved(b.into_patch ? b.via_first + via_n : b.via_first, X, Y, H);
  CHECK_NEAR(X, QX, 2e-5);
  CHECK_NEAR(Y, QY, 2e-5);
  CHECK_NEAR(wrap(H - QH), 0.0, 2e-5);
  // The floor piece: its cut moved by the edit is the jump (into: the moved
  // piece's first sample; out: the sample after the moved piece).
  const int cut = b.into_patch ? cn.first_sample + floor_n : cn.first_sample + cn.sample_count - floor_n;
  const RootSample& rc = tile.samples[static_cast<size_t>(cut)];
  const double ox = layout.origin_x + (b.cell % layout.width) * 1.6, oy = layout.origin_y + (b.cell / layout.width) * 1.6;
  double JX, JY, JH;
  moved(b.into_patch ? b.via_first : b.via_first + via_n, JX, JY, JH);
  CHECK_NEAR(ox + rc.x + b.edit_dx, JX, 2e-5);
  CHECK_NEAR(oy + rc.y + b.edit_dy, JY, 2e-5);
  CHECK_NEAR(wrap(rc.yaw + b.edit_dyaw - JH), 0.0, 2e-5);
  for (int i = 0; i < floor_n; ++i)
    CHECK(b.samples[static_cast<size_t>(b.into_patch ? i : J + i)].frame ==
          tile.samples[static_cast<size_t>((b.into_patch ? cn.first_sample : cut) + i)].frame);
  double arc = 0;
  const int a = b.into_patch ? cn.first_sample : cut, z = b.into_patch ? cut : cn.first_sample + cn.sample_count - 1;
  for (int i = a; i < z; ++i)
    arc += std::hypot(tile.samples[static_cast<size_t>(i) + 1].x - tile.samples[static_cast<size_t>(i)].x,
                      tile.samples[static_cast<size_t>(i) + 1].y - tile.samples[static_cast<size_t>(i)].y);
  CHECK(std::hypot(b.edit_dx, b.edit_dy) <= std::min(prm.max_position_edit, prm.position_edit_per_metre * arc) + 1e-6);
  CHECK(std::abs(b.edit_dyaw) <= std::min(prm.max_heading_edit, prm.heading_edit_per_metre * arc) + 1e-6);
  CHECK(b.pose_distance < prm.pose_threshold);
  CHECK(b.jump_pose_distance < prm.pose_threshold);
  return arc;
}

// The LibraryMotion frame a bridge reaches the portal with (into: the
// sample after its last; out: its first).
int portal_frame(const Patch& tile, const Bridge& b) {
  const int n = static_cast<int>(b.samples.size());
  if (!b.into_patch) return b.samples.front().frame;
  if (b.jump >= 0) return tile.samples[static_cast<size_t>(b.via_first + n - b.jump)].frame;
  return tile.samples[static_cast<size_t>(tile.connections[static_cast<size_t>(b.tile_conn)].first_sample + n)].frame;
}

// Every property of the links the runtime relies on; bridges against the
// thresholds their direction ended with (PropLinks::report, widening).
void check_links(const Library& lib, const Layout& layout, const PropLinks& L, const pp::ConnectParams& given) {
  const Patch& tile = lib.patches[0];
  for (const Bridge& b : L.bridges) {
    const int d = b.into_patch ? 0 : 1;
    CHECK(L.report.widen_steps[d] >= 0 && L.report.widen_steps[d] <= given.widen_steps);
    const pp::ConnectParams prm = pp::widened(given, L.report.widen_steps[d]);
    CHECK_NEAR(L.report.pose_threshold[d], prm.pose_threshold, 1e-6);
    const Connection& cn = tile.connections[static_cast<size_t>(b.tile_conn)];
    const PlacedPart& part = L.parts[static_cast<size_t>(b.part)];
    const Patch& pp_ = lib.patches[static_cast<size_t>(part.patch)];
    const Portal& q = (b.into_patch ? pp_.entries : pp_.exits)[static_cast<size_t>(b.portal)];
    double QX, QY, QH;
    portal_world(q, part, QX, QY, QH);
    const double ox = layout.origin_x + (b.cell % layout.width) * 1.6, oy = layout.origin_y + (b.cell / layout.width) * 1.6;
    CHECK(!b.samples.empty());
    const int n = static_cast<int>(b.samples.size());
    if (b.jump >= 0) {
      check_motion_bridge(lib, layout, b, prm, QX, QY, QH);
      check_clear(lib, L, b, prm);
      continue;
    }
    CHECK(b.via_conn < 0 && b.via_cell < 0);
    // The cut sample of the tile connection (in: the one after the last
    // played; out: the first played) moved by the edit = the portal.
    const int cut = b.into_patch ? cn.first_sample + n : cn.first_sample + cn.sample_count - n;
    CHECK(cut >= cn.first_sample && cut < cn.first_sample + cn.sample_count);
    const RootSample& rc = tile.samples[static_cast<size_t>(cut)];
    CHECK_NEAR(ox + rc.x + b.edit_dx, QX, 1e-5);
    CHECK_NEAR(oy + rc.y + b.edit_dy, QY, 1e-5);
    CHECK_NEAR(wrap(rc.yaw + b.edit_dyaw - QH), 0.0, 1e-5);
    if (!b.into_patch) {
      CHECK_NEAR(b.samples.front().x, QX, 1e-5);
      CHECK_NEAR(b.samples.front().y, QY, 1e-5);
      CHECK_NEAR(wrap(b.samples.front().yaw - QH), 0.0, 1e-5);
    }
    // The tile end is untouched: the tile connection's own first (in) or last (out) sample.
    const RootSample& t0 = tile.samples[static_cast<size_t>(b.into_patch ? cn.first_sample : cn.first_sample + cn.sample_count - 1)];
    const RootSample& s0 = b.into_patch ? b.samples.front() : b.samples.back();
    CHECK_NEAR(s0.x, ox + t0.x, 1e-5);
    CHECK_NEAR(s0.y, oy + t0.y, 1e-5);
    CHECK(s0.frame == t0.frame);
    // Edit within the linear-edit tolerance of the bridge's arc length.
    double arc = 0;
    const int a = b.into_patch ? cn.first_sample : cut, z = b.into_patch ? cut : cn.first_sample + cn.sample_count - 1;
    for (int i = a; i < z; ++i)
      arc += std::hypot(tile.samples[static_cast<size_t>(i) + 1].x - tile.samples[static_cast<size_t>(i)].x,
                        tile.samples[static_cast<size_t>(i) + 1].y - tile.samples[static_cast<size_t>(i)].y);
    CHECK(arc >= prm.min_length - 1e-6);
    CHECK(std::hypot(b.edit_dx, b.edit_dy) <= std::min(prm.max_position_edit, prm.position_edit_per_metre * arc) + 1e-6);
    CHECK(std::abs(b.edit_dyaw) <= std::min(prm.max_heading_edit, prm.heading_edit_per_metre * arc) + 1e-6);
    CHECK(b.pose_distance < prm.pose_threshold);
    // Frames played are the tile's own.
    for (int i = 0; i < n; ++i)
      CHECK(b.samples[static_cast<size_t>(i)].frame ==
            tile.samples[static_cast<size_t>((b.into_patch ? cn.first_sample : cut) + i)].frame);
    check_clear(lib, L, b, prm);
  }
  const pp::ConnectParams& prm = given;
  // Blocked = brute force over every cell and connection: the pelvis path
  // within clearance of a footprint, or a joint within joint_clearance of a box.
  std::set<std::pair<int, int>> want, got, ambiguous;
  for (int c = 0; c < static_cast<int>(layout.cells.size()); ++c) {
    const double ox = layout.origin_x + (c % layout.width) * 1.6, oy = layout.origin_y + (c / layout.width) * 1.6;
    for (int k = 0; k < static_cast<int>(tile.connections.size()); ++k) {
      const Connection& cn = tile.connections[static_cast<size_t>(k)];
      bool hit = false;
      for (int i = cn.first_sample; i < cn.first_sample + cn.sample_count && !hit; ++i)
        for (const PlacedPart& pt : L.parts)
          if (solid_distance(lib.patches[static_cast<size_t>(pt.patch)], pt, ox + tile.samples[static_cast<size_t>(i)].x,
                             oy + tile.samples[static_cast<size_t>(i)].y) <= prm.clearance)
            hit = true;
      for (int i = cn.first_sample; i < cn.first_sample + cn.sample_count && !hit; ++i) {
        const RootSample& r = tile.samples[static_cast<size_t>(i)];
        // Strictly inside the grown box (the library tests <= the margin as clear).
        if (joints_touch(lib, L.parts, r.frame, ox + r.x, oy + r.y, r.yaw, prm.joint_clearance + 1e-6)) {
          // A joint on the boundary within float error: accept either way.
          if (joints_touch(lib, L.parts, r.frame, ox + r.x, oy + r.y, r.yaw, prm.joint_clearance - 1e-6)) hit = true;
          else ambiguous.insert({c, k});
        }
      }
      if (hit) want.insert({c, k});
    }
  }
  for (size_t i = 0; i < L.blocked_cell.size(); ++i) got.insert({L.blocked_cell[i], L.blocked_conn[i]});
  CHECK(got.size() == L.blocked_cell.size());  // no duplicates
  for (const auto& a : ambiguous) {
    want.erase(a);
    got.erase(a);
  }
  CHECK(want == got);
}

// Box sets for the clearance shortcuts' tests: low (legs only), high (arms
// only) and two boxes at once, at several headings.
std::vector<std::vector<pp::PlacedBox>> clearance_box_sets() {
  auto box = [](double x, double y, double yaw, Patch::Solid s) {
    pp::PlacedBox b;
    b.x = x;
    b.y = y;
    b.c = std::cos(yaw);
    b.s = std::sin(yaw);
    b.box = s;
    return b;
  };
  const Patch::Solid low{0, 0, 0, 0.3f, 0.2f, 0.25f}, high{0, 0, 0.9f, 0.4f, 0.3f, 1.4f};
  const Patch::Solid thin{0, 0, 0.1f, 0.05f, 0.6f, 0.5f};
  return {{box(0.1, -0.1, 0.3, low)}, {box(-0.2, 0.1, -1.1, high)}, {box(0.0, 0.2, 2.0, low), box(0.2, -0.3, 0.7, thin)}};
}

// Uniform draws in [lo, hi) from a fixed linear congruential stream, so the
// random poses are the same on every platform.
struct UniformDraws {
  unsigned seed;
  double operator()(double lo, double hi) {
    seed = seed * 1664525u + 1013904223u;
    return lo + (hi - lo) * static_cast<double>(seed >> 8) / static_cast<double>(1u << 24);
  }
};

// 5 x 4 cells with the origin off zero, where the many-placement tests put props.
Layout shifted_layout() {
  Layout layout = test_layout(5, 4);
  layout.origin_x = -1.0;
  layout.origin_y = 0.5;
  return layout;
}

}  // namespace

TEST(single_prop_bridges_land_on_the_portals) {
  const Library lib = test_library();
  const Layout layout = test_layout();
  PropInstance inst;
  inst.name = "hurdle A";
  inst.patch = 1;
  inst.x = 2.12;
  inst.y = 2.43;
  inst.yaw = 0.03;
  pp::ConnectParams prm;
  const PropLinks L = pp::connect_prop(lib, layout, inst, prm);
  CHECK(L.parts.size() == 1);
  // The patch box centre is the instance position.
  const double c = std::cos(inst.yaw), s = std::sin(inst.yaw);
  CHECK_NEAR(L.parts[0].x + c * 0.5 - s * 0.3, inst.x, 1e-6);
  CHECK_NEAR(L.parts[0].y + s * 0.5 + c * 0.3, inst.y, 1e-6);
  int in = 0, out = 0;
  for (const Bridge& b : L.bridges) (b.into_patch ? in : out) += 1;
  CHECK(in > 0);
  CHECK(out > 0);
  CHECK(!L.blocked_cell.empty());
  check_links(lib, layout, L, prm);
  // One bridge per (cell, tile entry, portal) into the patch at most.
  std::set<std::tuple<int, int, int, int>> keys;
  for (const Bridge& b : L.bridges)
    if (b.into_patch) CHECK(keys.insert({b.cell, b.tile_entry, b.part, b.portal}).second);
}

// The cache is the caller's: results with one are those without, it keeps
// one index per tile and one joint table, a tile edited into new arrays is
// not mistaken for the cached one, and clear() empties it.
TEST(caller_owned_cache_changes_nothing_but_time) {
  Library lib = test_library();
  const Layout layout = test_layout();
  PropInstance inst;
  inst.name = "hurdle B";
  inst.patch = 1;
  inst.x = 2.3;
  inst.y = 2.2;
  inst.yaw = 0.4;
  auto same = [](const PropLinks& a, const PropLinks& b) {
    if (a.bridges.size() != b.bridges.size() || a.blocked_conn != b.blocked_conn || a.blocked_cell != b.blocked_cell)
      return false;
    for (size_t i = 0; i < a.bridges.size(); ++i) {
      const Bridge &x = a.bridges[i], &y = b.bridges[i];
      if (x.tile_conn != y.tile_conn || x.cell != y.cell || x.samples.size() != y.samples.size()) return false;
      for (size_t k = 0; k < x.samples.size(); ++k)
        if (x.samples[k].x != y.samples[k].x || x.samples[k].y != y.samples[k].y) return false;
    }
    return true;
  };
  pp::ConnectCache cache;
  CHECK(cache.tile_count() == 0 && cache.bytes() == 0);
  const PropLinks alone = pp::connect_prop(lib, layout, inst);
  const PropLinks first = pp::connect_prop(lib, layout, inst, {}, cache);
  CHECK(cache.tile_count() == 1 && cache.bytes() > 0);
  const PropLinks again = pp::connect_prop(lib, layout, inst, {}, cache);
  CHECK(cache.tile_count() == 1);
  CHECK(same(alone, first) && same(first, again));
  // Shift every tile sample 4 cm into new arrays: a stale index would keep
  // the old cuts.
  std::vector<RootSample> moved = lib.patches[0].samples;
  for (RootSample& r : moved) r.x += 0.04f;
  lib.patches[0].samples = std::move(moved);
  const PropLinks fresh = pp::connect_prop(lib, layout, inst);
  const PropLinks cached = pp::connect_prop(lib, layout, inst, {}, cache);
  CHECK(same(fresh, cached));
  CHECK(!same(first, cached));
  CHECK(cache.tile_count() == 2);
  cache.clear();
  CHECK(cache.tile_count() == 0 && cache.bytes() == 0);
}

TEST(many_placements_keep_every_property) {
  const Library lib = test_library();
  const Layout layout = shifted_layout();
  UniformDraws uniform{99u};
  auto rnd = [&]() { return uniform(0.0, 1.0); };
  pp::ConnectParams prm;
  prm.clearance = 0.05;
  int bridges = 0;
  for (int t = 0; t < 40; ++t) {
    PropInstance inst;
    inst.name = "p" + std::to_string(t);
    inst.patch = t % 3 == 0 ? 2 : 1;
    inst.periods = t % 3 == 0 ? t % 4 : 0;
    inst.x = -1.0 + 1.0 + rnd() * 5.0;
    inst.y = 0.5 + 1.0 + rnd() * 4.0;
    inst.yaw = t % 2 ? (rnd() - 0.5) * 0.4 : kPi / 2 * static_cast<double>(t % 4) + (rnd() - 0.5) * 0.2;
    PropLinks L;
    try {
      L = pp::connect_prop(lib, layout, inst, prm);
    } catch (const Error& e) {
      CHECK(std::string(e.what()).find("off the floor") != std::string::npos);
      continue;
    }
    bridges += static_cast<int>(L.bridges.size());
    check_links(lib, layout, L, prm);
  }
  CHECK(bridges > 20);
}

// The joint pass runs as tasks on params.threads threads: the links are
// the same for any count (and check_links above holds them to a brute force).
TEST(any_thread_count_gives_the_same_links) {
  const Library lib = test_library();
  const Layout layout = shifted_layout();
  UniformDraws uniform{7u};
  auto rnd = [&]() { return uniform(0.0, 1.0); };
  size_t blocked = 0;
  for (int t = 0; t < 12; ++t) {
    PropInstance inst;
    inst.name = "p" + std::to_string(t);
    inst.patch = t % 3 == 0 ? 2 : 1;
    inst.periods = t % 3 == 0 ? 1 + t % 3 : 0;
    inst.x = 1.0 + rnd() * 3.0;
    inst.y = 1.5 + rnd() * 2.0;
    inst.yaw = (rnd() - 0.5) * 6.0;
    std::vector<PropLinks> got;
    for (int threads : {1, 2, 3}) {
      pp::ConnectParams prm;
      prm.threads = threads;
      try {
        got.push_back(pp::connect_prop(lib, layout, inst, prm));
      } catch (const Error& e) {
        CHECK(std::string(e.what()).find("off the floor") != std::string::npos);
      }
    }
    if (got.size() != 3) continue;
    blocked += got[0].blocked_conn.size();
    for (size_t k = 1; k < got.size(); ++k) {
      CHECK(got[k].blocked_cell == got[0].blocked_cell && got[k].blocked_conn == got[0].blocked_conn);
      CHECK(got[k].bridges.size() == got[0].bridges.size());
    }
  }
  CHECK(blocked > 0);
}

TEST(rows_place_parts_and_connect_only_outer_faces) {
  const Library lib = test_library();
  const Layout layout = test_layout(6, 3);
  PropInstance inst;
  inst.name = "hurdles";
  inst.patch = 2;
  inst.periods = 2;
  inst.x = 3.6;
  inst.y = 2.4;
  inst.yaw = 0.0;
  pp::ConnectParams prm;
  const PropLinks L = pp::connect_prop(lib, layout, inst, prm);
  CHECK(L.parts.size() == 4);
  const int want_patch[4] = {2, 3, 3, 4};
  for (int i = 0; i < 4; ++i) {
    CHECK(L.parts[static_cast<size_t>(i)].patch == want_patch[i]);
    CHECK_NEAR(L.parts[static_cast<size_t>(i)].x + 0.5, 3.6 + 1.0 * i, 1e-6);
    CHECK_NEAR(L.parts[static_cast<size_t>(i)].y + 0.3, 2.4, 1e-6);
  }
  bool lower_in = false, upper_out = false;
  for (const Bridge& b : L.bridges) {
    const Patch& p = lib.patches[static_cast<size_t>(L.parts[static_cast<size_t>(b.part)].patch)];
    const Portal& q = (b.into_patch ? p.entries : p.exits)[static_cast<size_t>(b.portal)];
    // Outer faces only: face 3 of the lower end, face 1 of the upper end.
    CHECK((b.part == 0 && q.face == 3) || (b.part == 3 && q.face == 1));
    lower_in |= b.into_patch && b.part == 0;
    upper_out |= !b.into_patch && b.part == 3;
  }
  CHECK(lower_in);
  CHECK(upper_out);
  check_links(lib, layout, L, prm);
}

TEST(pose_threshold_and_open_sides_are_respected) {
  const Library lib = test_library();
  PropInstance inst;
  inst.name = "h";
  inst.patch = 1;
  inst.x = 2.12;
  inst.y = 2.43;
  pp::ConnectParams strict;
  strict.pose_threshold = 1e-6;  // only exactly the entry's pose (gait frames 8 and 40)
  const PropLinks L = pp::connect_prop(lib, test_layout(), inst, strict);
  for (const Bridge& b : L.bridges) CHECK(portal_frame(lib.patches[0], b) % kPeriod == (b.into_patch ? 8 : 12));
  // A cell whose west neighbour is empty cannot take walks from the west.
  Layout l = test_layout();
  for (int j = 0; j < 4; ++j) l.at(0, j).type = CellType::Empty;
  const PropLinks M = pp::connect_prop(lib, l, inst);
  for (const Bridge& b : M.bridges) {
    CHECK(b.cell % 4 != 0);
    const Patch& tile = lib.patches[0];
    const Connection& cn = tile.connections[static_cast<size_t>(b.tile_conn)];
    if (b.cell % 4 == 1) CHECK(tile.entries[static_cast<size_t>(cn.entry)].side != Side::West);
  }
  CHECK(pp::cell_masks(l)[static_cast<size_t>(l.index(1, 1))] == 0b0111);
}

TEST(bad_instances_fail_naming_the_problem) {
  const Library lib = test_library();
  const Layout layout = test_layout();
  const std::string before = library_to_bytes(lib);
  PropInstance inst;
  inst.name = "chair 3";
  inst.patch = 1;
  inst.x = 2.4;
  inst.y = 2.4;
  auto with = [&](auto change) {
    PropInstance i = inst;
    change(i);
    return i;
  };
  CHECK_THROWS(pp::connect_prop(lib, layout, with([](PropInstance& i) { i.patch = 9; })),
               "prop 'chair 3': patch index 9 is not in the library");
  CHECK_THROWS(pp::connect_prop(lib, layout, with([](PropInstance& i) { i.patch = 0; })), "is a floor tile");
  CHECK_THROWS(pp::connect_prop(lib, layout, with([](PropInstance& i) { i.patch = 3; })), "row middle");
  CHECK_THROWS(pp::connect_prop(lib, layout, with([](PropInstance& i) { i.patch = 4; })),
               "is the upper end of a row: place the row by its lower end (patch 2)");
  CHECK_THROWS(pp::connect_prop(lib, layout, with([](PropInstance& i) {
                 i.patch = 2;
                 i.periods = -1;
               })),
               "periods must be >= 0");
  CHECK_THROWS(pp::connect_prop(lib, layout, with([](PropInstance& i) { i.periods = 2; })), "not a row");
  CHECK_THROWS(pp::connect_prop(lib, layout, with([](PropInstance& i) { i.x = std::nan(""); })), "finite");
  CHECK_THROWS(pp::connect_prop(lib, layout, with([](PropInstance& i) { i.x = 40; })), "off the floor");
  Layout holes = layout;
  holes.at(1, 1).type = CellType::Empty;
  CHECK_THROWS(pp::connect_prop(lib, holes, inst), "off the floor");
  Library other = lib;
  other.patches[1].entries[0].pose_frame = 500;
  CHECK_THROWS(pp::connect_prop(other, layout, inst), "pose frame 500 outside the library motion");
  Library no_motion = lib;
  no_motion.motion = LibraryMotion{};
  CHECK_THROWS(pp::connect_prop(no_motion, layout, inst), "prop 'chair 3': the library has no motion");
  pp::ConnectParams bad;
  bad.pose_threshold = 0;
  CHECK_THROWS(pp::connect_prop(lib, layout, inst, bad), "pose_threshold");
  bad = {};
  bad.joint_weights = {1.0, 2.0};
  CHECK_THROWS(pp::connect_prop(lib, layout, inst, bad), "joint_weights has 2 values");
  CHECK(library_to_bytes(lib) == before);
}

TEST(solid_survives_the_file) {
  Library lib = test_library();
  const Library back = library_from_bytes(library_to_bytes(lib), "mem");
  CHECK(back.patches[1].solid.min_x == 0.35f && back.patches[1].solid.max_y == 0.4f);
  CHECK(back.patches[0].solid.empty());
}

// The feet reach ~0.3 m ahead of and behind the pelvis: with a small pelvis
// clearance, tile walks passing beside the solid keep their pelvis out of it
// but swing a foot through it. Those must be blocked too (and bridges keep
// every joint out); the old pelvis-only rule let them through.
TEST(joints_keep_out_of_the_solid) {
  const Library lib = test_library();
  const Layout layout = test_layout();
  PropInstance inst;
  inst.name = "low hurdle";
  inst.patch = 1;
  // The solid spans y 2.05..2.25: the walks along y = 2.0 pass 5 cm from it,
  // their left foot (0.1 m to the side) through it.
  inst.x = 2.4;
  inst.y = 2.15;
  inst.yaw = 0.0;
  pp::ConnectParams prm;
  prm.clearance = 0.02;
  const PropLinks L = pp::connect_prop(lib, layout, inst, prm);
  check_links(lib, layout, L, prm);
  // Some blocked connection keeps its pelvis path farther than the clearance:
  // only a joint blocked it.
  const Patch& tile = lib.patches[0];
  int by_joints = 0;
  for (size_t i = 0; i < L.blocked_cell.size(); ++i) {
    const int c = L.blocked_cell[i];
    const Connection& cn = tile.connections[static_cast<size_t>(L.blocked_conn[i])];
    const double ox = (c % layout.width) * 1.6, oy = (c / layout.width) * 1.6;
    double nearest = 1e9;
    for (int k = cn.first_sample; k < cn.first_sample + cn.sample_count; ++k)
      nearest = std::min(nearest, solid_distance(lib.patches[1], L.parts[0], ox + tile.samples[static_cast<size_t>(k)].x,
                                                 oy + tile.samples[static_cast<size_t>(k)].y));
    by_joints += nearest > prm.clearance;
  }
  CHECK(by_joints > 0);
  // A wider joint clearance blocks a superset; joints exactly touching (0) still count.
  pp::ConnectParams touching = prm, wide = prm;
  touching.joint_clearance = 0;
  wide.joint_clearance = 0.1;
  const PropLinks P = pp::connect_prop(lib, layout, inst, touching), Q = pp::connect_prop(lib, layout, inst, wide);
  check_links(lib, layout, P, touching);
  check_links(lib, layout, Q, wide);
  std::set<std::pair<int, int>> p, l, q;
  for (size_t i = 0; i < P.blocked_cell.size(); ++i) p.insert({P.blocked_cell[i], P.blocked_conn[i]});
  for (size_t i = 0; i < L.blocked_cell.size(); ++i) l.insert({L.blocked_cell[i], L.blocked_conn[i]});
  for (size_t i = 0; i < Q.blocked_cell.size(); ++i) q.insert({Q.blocked_cell[i], Q.blocked_conn[i]});
  for (const auto& k : p) CHECK(l.count(k) == 1);
  for (const auto& k : l) CHECK(q.count(k) == 1);
  CHECK(q.size() > l.size());
}

// Entry poses that no floor frame matches at the given threshold: the search
// widens within its bounds, records the thresholds it used, and when it
// still finds nothing says why (the closest pose) and what would help.
TEST(widening_finds_bridges_and_reports_why_not) {
  Library lib = test_library();
  // A crouched copy of gait frame 8 (pelvis 0.1 m lower) that no tile
  // connection plays: the entries' pose.
  const size_t J = static_cast<size_t>(lib.motion.skeleton.size());
  const std::vector<float> rot8(lib.motion.rotations.begin() + static_cast<std::ptrdiff_t>(8 * J * 4),
                                lib.motion.rotations.begin() + static_cast<std::ptrdiff_t>(9 * J * 4));
  lib.motion.rotations.insert(lib.motion.rotations.end(), rot8.begin(), rot8.end());
  for (float v : {0.f, 0.f, 0.8f}) lib.motion.root_offsets.push_back(v);
  for (Portal& q : lib.patches[1].entries) q.pose_frame = kFrames;
  const Layout layout = test_layout();
  PropInstance inst;
  inst.name = "odd hurdle";
  inst.patch = 1;
  inst.x = 2.12;
  inst.y = 2.43;
  pp::ConnectParams strict;
  strict.widen_steps = 0;
  strict.pose_threshold = 1e-4;
  const PropLinks A = pp::connect_prop(lib, layout, inst, strict);
  int in = 0;
  for (const Bridge& b : A.bridges) in += b.into_patch;
  CHECK(in == 0);
  double closest = 1e9;
  for (const PortalReport& q : A.report.portals)
    if (q.into_patch && q.closest_pose >= 0) closest = std::min(closest, static_cast<double>(q.closest_pose));
  CHECK(closest > 1e-4 && closest < 1.0);
  CHECK(A.report.problem.find("prop 'odd hurdle' cannot be used: no bridge into the patch: the closest floor pose is") !=
        std::string::npos);
  CHECK(A.report.advice.find("raise pose_threshold to") != std::string::npos);
  CHECK(A.report.widen_steps[0] == 0);
  // Widened up to just past the closest pose: found, at a recorded threshold.
  pp::ConnectParams wide = strict;
  wide.widen_steps = 4;
  wide.pose_threshold = closest / 1.5;
  wide.widen_pose_factor = 2.0;
  const PropLinks B = pp::connect_prop(lib, layout, inst, wide);
  in = 0;
  for (const Bridge& b : B.bridges)
    if (b.into_patch) {
      ++in;
      CHECK(b.pose_distance < B.report.pose_threshold[0]);
    }
  CHECK(in > 0);
  CHECK(B.report.widen_steps[0] >= 1 && B.report.widen_steps[0] <= 4);
  CHECK(B.report.pose_threshold[0] > wide.pose_threshold && B.report.pose_threshold[0] <= 2 * wide.pose_threshold + 1e-6);
  CHECK(B.report.widen_steps[1] == 0);  // the exits matched at once
  CHECK(B.report.problem.empty());
  // The widened search is the plain search at the widened values.
  pp::ConnectParams same = pp::widened(wide, B.report.widen_steps[0]);
  same.widen_steps = 0;
  const PropLinks C = pp::connect_prop(lib, layout, inst, same);
  int in_c = 0;
  for (const Bridge& b : C.bridges) in_c += b.into_patch;
  CHECK(in_c == in);
  // A prop on a lone cell: no floor motion reaches it, said in words.
  Layout lone = test_layout();
  for (Cell& c : lone.cells) c.type = CellType::Empty;
  lone.at(1, 1).type = CellType::Walkable;
  const PropLinks D = pp::connect_prop(lib, lone, inst);
  CHECK(D.bridges.empty());
  CHECK(D.report.problem.find("no floor tile motion passes any of its 2 entrys") == std::string::npos);
  CHECK(D.report.problem.find("no floor tile motion passes any of its 2 entries") != std::string::npos);
  CHECK(D.report.problem.find("no bridge out of the patch") != std::string::npos);
  CHECK(D.report.advice.find("move the prop onto open floor") != std::string::npos);
  CHECK(D.report.widen_steps[0] == 3 && D.report.widen_steps[1] == 3);
}

// The bridge search over the library's motion. The walk tile's gait phase
// is tied to the position along each walk (frame 8 lies 0, 0.4, 0.8, 1.2 m
// from a cell's west edge), so an entry 0.2 m from those points, asking for
// exactly frame 8's pose, has no one-cut bridge (the position edit is at
// most 0.15 m). One slower walk in the tile (4 cm per frame, playing frame
// 8 at 1.28 m) placed on the entry and followed back reaches the floor's
// phase 0.8 m back (1 cm per frame slower: 0.2 m in 20 frames): a jump
// into an ordinary walk there joins the entry.
TEST(bridges_search_the_library_motion) {
  Library lib = test_library();
  Patch& tile = lib.patches[0];
  Connection slow;
  slow.entry = 9;  // west side, 1.2 m up: walking +X
  slow.exit = 5;   // straight across
  slow.first_sample = static_cast<int>(tile.samples.size());
  for (int i = 0; i < 40; ++i) {
    RootSample r;
    r.frame = (40 + i) % kFrames;
    r.x = 0.04f * static_cast<float>(i);
    r.y = tile.entries[9].y;
    r.yaw = tile.entries[9].heading;
    tile.samples.push_back(r);
  }
  slow.sample_count = 40;
  tile.connections.push_back(slow);
  const Layout layout = test_layout(5, 4);
  PropInstance inst;
  inst.name = "off-phase hurdle";
  inst.patch = 1;
  // West entry at (3.8, 2.0): 0.6 m into cell column 2, on its 0.4 m walk
  // line; the jump lands in column 1 (column 0 cannot play walks from the
  // west: nothing lies west of it).
  inst.x = 4.3;
  inst.y = 2.0;
  pp::ConnectParams exact;
  exact.pose_threshold = 1e-6;
  exact.widen_steps = 0;
  exact.motion_search_below = 0;
  auto into = [](const PropLinks& L, bool jumps) {
    int n = 0;
    for (const Bridge& b : L.bridges) n += b.into_patch && (b.jump >= 0) == jumps;
    return n;
  };
  const PropLinks cut_only = pp::connect_prop(lib, layout, inst, exact);
  CHECK(into(cut_only, false) == 0 && into(cut_only, true) == 0);
  pp::ConnectParams motion = exact;
  motion.motion_search_below = 8;
  const PropLinks M = pp::connect_prop(lib, layout, inst, motion);
  CHECK(into(M, false) == 0);
  // The west entry (0) is joined through the slow walk; the east entry (at
  // a cell edge, where every walk of the cell to its east ends 5 cm short)
  // by the gait's own continuation of a walk past its end.
  int west = 0;
  for (const Bridge& b : M.bridges)
    if (b.into_patch && b.portal == 0) {
      ++west;
      CHECK(b.via_conn == static_cast<int>(tile.connections.size()) - 1);  // the slow walk
      CHECK(b.jump_pose_distance < motion.pose_threshold);  // the same frame either side of the jump
    }
  CHECK(west > 0);
  int reported = 0;
  for (const PortalReport& q : M.report.portals) {
    reported += q.motion_bridges;
    // Motion bridges only fill a portal up to motion_search_below.
    CHECK(q.motion_bridges == 0 || q.bridges <= motion.motion_search_below);
  }
  CHECK(reported == static_cast<int>(std::count_if(M.bridges.begin(), M.bridges.end(),
                                                   [](const Bridge& b) { return b.jump >= 0; })));
  CHECK(M.report.problem.find("no bridge into") == std::string::npos);
  check_links(lib, layout, M, motion);
  // Never fewer bridges than the one-cut search, at the defaults too.
  const PropLinks D0 = pp::connect_prop(lib, layout, inst, [] { pp::ConnectParams p; p.motion_search_below = 0; return p; }());
  const PropLinks D = pp::connect_prop(lib, layout, inst);
  CHECK(D.bridges.size() >= D0.bridges.size());
  check_links(lib, layout, D, pp::ConnectParams{});
}

// The joint pass's shortcut (connect_clearance.h at_heights): testing only a
// frame's joints at the boxes' heights gives clear()'s answer for every
// frame and pose, with boxes low (legs only), high (arms only) and two at
// once, and its reach is reach_at_box_heights'.
TEST(joints_at_box_heights_answer_as_the_whole_body) {
  const auto table = std::make_shared<const pp::FramePositions>(pp::compute_frame_positions(gait_motion()));
  const std::vector<std::vector<pp::PlacedBox>> sets = clearance_box_sets();
  UniformDraws uniform{12345u};
  for (const auto& boxes : sets) {
    const pp::JointClearance body(table, boxes, 0.02);
    std::vector<std::int32_t> joints;
    int blocked = 0, cleared = 0;
    for (int f = 0; f < table->frames; ++f) {
      const pp::JointClearance::AtHeights at = body.at_heights(f, joints);
      CHECK(at.reach == body.reach_at_box_heights(f));
      for (int k = 0; k < 200; ++k) {
        const double X = uniform(-0.8, 0.8), Y = uniform(-0.8, 0.8), yaw = uniform(-kPi, kPi);
        const bool whole = body.clear(f, X, Y, yaw);
        CHECK(body.clear(f, X, Y, yaw, at, joints.data()) == whole);
        (whole ? cleared : blocked) += 1;
      }
    }
    CHECK(blocked > 100);  // both answers met often: the check can fail
    CHECK(cleared > 100);
  }
}

// The blocked pass reads a record's joints only when its reach class
// (reach_classes.h) can reach the solid from its bin: every record of a
// prepared bin gets the smallest class whose bound is at least its search
// reach (its frame's joints at the boxes' heights; a larger class would
// only test more, a smaller one skip a record that can touch), the bin's
// top is the largest, and first_reaching is the first class the pass's own
// reach test (nearest > reach + grown) would not skip. Bins not prepared
// are left alone.
TEST(reach_classes_bound_every_record_of_a_bin) {
  const auto table = std::make_shared<const pp::FramePositions>(pp::compute_frame_positions(gait_motion()));
  const pp::TileIndex ix(straight_tile());
  using RC = pp::ReachClasses;
  for (const auto& boxes : clearance_box_sets()) {
    const pp::JointClearance body(table, boxes, 0.02);
    const pp::JointsAtHeights heights = pp::joints_at_heights(body);
    RC reach(ix, heights);
    int bins = 0, records = 0, skipped = 0;
    std::set<int> distinct;
    ix.for_each_bin(-1.0, -1.0, 3.0, 3.0, [&](const pp::TileIndex::Bin& bin) {
      if (bin.row % 2) {  // every other row stays unprepared
        CHECK(!reach.prepared(bin));
        ++skipped;
        return;
      }
      reach.prepare(bin);
      reach.prepare(bin);  // twice: the same
      CHECK(reach.prepared(bin));
      ++bins;
      const std::uint8_t* c = reach.of(bin);
      int top = 0;
      for (std::int32_t i = 0; i < bin.count; ++i) {
        const double r = heights.search_reach(bin.recs[i].frame);
        CHECK(RC::bound(c[i]) >= r);
        CHECK(c[i] == 0 || RC::bound(c[i] - 1) < r);
        CHECK(c[i] < RC::kUnbounded);
        top = std::max(top, static_cast<int>(c[i]));
        distinct.insert(c[i]);
        ++records;
      }
      CHECK(reach.top(bin) == top);
    });
    CHECK(bins > 10 && skipped > 10 && records > 100);
    CHECK(distinct.size() >= 2);  // frames of several reaches: not trivially one class
  }
  CHECK(RC::class_of(0.0) == 0 && RC::class_of(-1.0) == 0);
  CHECK(RC::class_of(0.3) == 30 && RC::bound(30) >= 0.3 && RC::bound(29) < 0.3);
  CHECK(RC::class_of(1e9) == RC::kUnbounded && RC::class_of(std::nan("")) == RC::kUnbounded);
  CHECK(RC::bound(RC::kUnbounded) > 1e300);
  // first_reaching against the pass's own test, around class boundaries.
  UniformDraws uniform{4242u};
  for (int k = 0; k < 20000; ++k) {
    const double grown = uniform(0.0, 0.05);
    const double nearest = k % 2 ? uniform(-0.1, 2.7) : (k % 300) * RC::kStep + grown + uniform(-1e-12, 1e-12);
    const int need = RC::first_reaching(nearest, grown);
    CHECK(need >= 0 && need <= RC::kUnbounded);
    if (need > 0) CHECK(RC::bound(need - 1) + grown < nearest);  // skipped: the pass would skip it
    CHECK(!(RC::bound(need) + grown < nearest));                 // read
  }
}

// The blocked pass's per-box test (connect_clearance.h clear_of_box: the
// heading's cosine and sine from a table, the tests widened by what that
// rounding can move a joint, exact trigonometry when undecided) answers as
// clear() for every box set, both on random poses and with a joint placed
// 1e-6 .. 1e-3 m inside and outside a box face, where the table's heading
// alone (up to ~4e-4 m off at 1 m reach) would answer wrongly.
TEST(table_heading_answers_as_exact_trigonometry) {
  const auto table = std::make_shared<const pp::FramePositions>(pp::compute_frame_positions(gait_motion()));
  const std::vector<std::vector<pp::PlacedBox>> sets = clearance_box_sets();
  UniformDraws uniform{777u};
  const double g = 0.02;
  const double offsets[] = {1e-6, 1e-5, 1e-4, 3e-4, 1e-3};
  for (const auto& boxes : sets) {
    const pp::JointClearance body(table, boxes, g);
    const pp::JointsAtHeights all = pp::joints_at_heights(body);
    CHECK(all.frames.size() == static_cast<size_t>(table->frames));
    int blocked = 0, cleared = 0;
    auto check_pose = [&](int f, double X, double Y, double yaw) {
      const pp::JointClearance::AtHeights& at = all.frames[static_cast<size_t>(f)];
      bool every = true;
      for (size_t b = 0; b < boxes.size(); ++b) every = body.clear_of_box(b, f, X, Y, yaw, at, all.joints.data()) && every;
      const bool whole = body.clear(f, X, Y, yaw);
      CHECK(every == whole);
      (whole ? cleared : blocked) += 1;
    };
    for (int f = 0; f < table->frames; ++f) {
      const pp::JointClearance::AtHeights& at = all.frames[static_cast<size_t>(f)];
      for (int k = 0; k < 50; ++k)  // random poses
        check_pose(f, uniform(-0.8, 0.8), uniform(-0.8, 0.8), static_cast<float>(uniform(-kPi, kPi)));
      if (at.count == 0) continue;
      // A joint at the boxes' heights put just inside or outside a side face.
      for (int k = 0; k < 40; ++k) {
        const int j = all.joints[static_cast<size_t>(at.first) +
                                 static_cast<size_t>(uniform(0, at.count - 1e-9))];
        const pp::PlacedBox& b = boxes[static_cast<size_t>(uniform(0, static_cast<double>(boxes.size()) - 1e-9))];
        const float* p = table->frame(f) + 3 * j;
        if (p[2] <= b.box.min_z - g || p[2] >= b.box.max_z + g) continue;
        const double yaw = static_cast<float>(uniform(-kPi, kPi));  // tile headings are floats
        const double e = offsets[k % 5] * (k % 2 ? 1 : -1);  // > 0 outside
        const int face = static_cast<int>(uniform(0, 4 - 1e-9));
        const double x0 = b.box.min_x - g, x1 = b.box.max_x + g, y0 = b.box.min_y - g, y1 = b.box.max_y + g;
        double u = uniform(x0 + 0.01, x1 - 0.01), v = uniform(y0 + 0.01, y1 - 0.01);
        if (face == 0) u = x0 - e;
        if (face == 1) u = x1 + e;
        if (face == 2) v = y0 - e;
        if (face == 3) v = y1 + e;
        const double tx = b.x + b.c * u - b.s * v, ty = b.y + b.s * u + b.c * v;
        const double c = std::cos(yaw), s = std::sin(yaw);
        check_pose(f, tx - (c * p[0] - s * p[1]), ty - (s * p[0] + c * p[1]), yaw);
      }
    }
    CHECK(blocked > 100);  // both answers met often: the check can fail
    CHECK(cleared > 100);
  }
}

// The bridge search's bounded pose distance (pose_distance.h
// to_target_below): every distance below the limit is to_target's bit for
// bit, every other one answers a value >= the limit (the limit when the sum
// stopped early, else the distance), in both metrics and
// at limits around the distances themselves.
TEST(bounded_pose_distance_answers_as_the_full_one) {
  const LibraryMotion m = gait_motion();
  const pp::FramePositions table = pp::compute_frame_positions(m);
  const int F = m.frame_count();
  int below = 0, above = 0;
  for (auto metric : {pp::ConnectParams::PoseMetric::Positions, pp::ConnectParams::PoseMetric::Rotations}) {
    pp::PoseDistance pose(m, table, {}, metric);
    for (int t = 0; t < F; t += 7) {
      pose.prepare(t);
      for (int a = 0; a < F; ++a) {
        const double d = pose.to_target(a);
        for (double limit : {d * 0.5, d * (1 - 1e-12), d, d * (1 + 1e-12), d * 2 + 1e-3}) {
          if (!(limit > 0)) continue;
          const double b = pose.to_target_below(a, limit);
          if (d < limit) {
            CHECK(b == d);
            ++below;
          } else {
            CHECK(b >= limit && d >= limit && (b == limit || b == d));
            ++above;
          }
        }
      }
    }
  }
  CHECK(below > 100 && above > 100);
}
