// Build reports and words (issue 11 B): turns between sides, tile kinds and
// missing ways in words, the entries' turn coverage, and the floor-reference
// root of the crowd runtime on the stick figure.
#include <cmath>
#include <string>

#include "check.h"
#include "library/floor_root.h"
#include "library/tile_words.h"
#include "stick_figure.h"
#include "tiles/source_report.h"

using namespace mp;

TEST(turns_between_sides) {
  CHECK(turn_between(Side::South, Side::North) == Turn::Straight);
  CHECK(turn_between(Side::South, Side::East) == Turn::Right);  // walking north, east is on the right
  CHECK(turn_between(Side::South, Side::West) == Turn::Left);
  CHECK(turn_between(Side::West, Side::West) == Turn::Back);
  CHECK(turn_between(Side::West, Side::South) == Turn::Right);  // walking east, south is on the right
}

TEST(kinds_and_sides_in_words) {
  CHECK(kind_words(15) == "omni (all four sides open)");
  CHECK(kind_words(0b1010) == "straight east-west");
  CHECK(kind_words(0b1100) == "corner north-west");
  CHECK(kind_words(0b1110) == "T without south");
  CHECK(kind_words(0b0010) == "dead end open to the east");
  CHECK(kind_words(0) == "closed (no side open)");
  CHECK(sides_words(0b0101) == "the south and north sides");
  CHECK(sides_words(0) == "no side");
}

namespace {
Patch two_sided_patch() {
  Patch p;
  for (Side s : {Side::South, Side::South, Side::East}) {
    Portal q;
    q.side = s;
    p.entries.push_back(q);
  }
  for (Side s : {Side::North, Side::East, Side::North}) {
    Portal q;
    q.side = s;
    p.exits.push_back(q);
  }
  Connection c;
  c.entry = 0, c.exit = 0;  // south -> north
  p.connections.push_back(c);
  c.entry = 1, c.exit = 1;  // south -> east
  p.connections.push_back(c);
  c.entry = 2, c.exit = 2;  // east -> north
  p.connections.push_back(c);
  return p;
}
}  // namespace

TEST(missing_ways_name_entries_and_turns) {
  const Patch p = two_sided_patch();
  CHECK(missing_ways(p, 0b0101) == "1 of its 2 entries from the south have no way out "
                                   "(a U-turn to the south or straight on to the north)");
  CHECK(missing_ways(p, 0b0111) == "");             // T without west: every open entry has a way
  CHECK(missing_ways(p, 0b1001) == "2 of its 2 entries from the south have no way out "
                                   "(a U-turn to the south or a left turn to the west)");
  CHECK(missing_ways(p, 0b1000) == "it has no entries on the west side");
}

TEST(turn_coverage_counts_entries_per_way) {
  PortalSet set;
  for (Side s : {Side::South, Side::East}) {
    PortalSeed e;
    e.side = s;
    set.entries.push_back(e);
    set.exits.push_back(e);
  }
  set.exits[0].side = Side::North;
  set.exits[1].side = Side::West;
  set.base_count = 2;
  std::vector<FoundConnection> found(3);
  found[0].entry = 0, found[0].exit = 0;  // south -> north: straight
  found[1].entry = 0, found[1].exit = 1;  // south -> west: left
  found[2].entry = 1, found[2].exit = 0;  // east -> north: right
  const TurnCoverage t = count_turns(set, found);
  CHECK(t.entries == 2);
  CHECK(t.with_turn[static_cast<int>(Turn::Straight)] == 1);
  CHECK(t.with_turn[static_cast<int>(Turn::Left)] == 1);
  CHECK(t.with_turn[static_cast<int>(Turn::Right)] == 1);
  CHECK(t.with_turn[static_cast<int>(Turn::Back)] == 0);
  CHECK(t.with_all == 0);
}

namespace {
std::vector<rt::V3> rest_offsets(const LibraryMotion& mo) {
  std::vector<rt::V3> o;
  for (const Joint& j : mo.skeleton.joints)
    o.push_back({static_cast<float>(j.offset.x()), static_cast<float>(j.offset.y()), static_cast<float>(j.offset.z())});
  return o;
}
}  // namespace

TEST(floor_root_detected_from_the_data) {
  // The stick figure's joint 0 rides at the pelvis (0.9 m up): not a floor root.
  LibraryMotion at_pelvis = mp_test::stick_figure_gait(32, 32, 1, 0.02);
  CHECK(!detect_floor_root(at_pelvis, rest_offsets(at_pelvis)).active);
  // Joint 0 on the floor, the pelvis 0.9 m above it: a floor root.
  LibraryMotion floor = at_pelvis;
  floor.skeleton.joints[1].offset = Vec3(0, 0, 0.9);
  for (int f = 0; f < floor.frame_count(); ++f) floor.root_offsets[static_cast<size_t>(f) * 3 + 2] = 0.01f;
  const FloorRoot r = detect_floor_root(floor, rest_offsets(floor));
  CHECK(r.active);
  CHECK(r.chain.size() == 1 && r.chain[0] == 1);
  CHECK_NEAR(r.forward.x, 1.0, 1e-3);  // the pelvis' heading axis: +X in the canonical frame
}

TEST(floor_root_stands_under_the_pelvis_and_turns_with_it) {
  LibraryMotion floor = mp_test::stick_figure_gait(32, 32, 1, 0.02);
  floor.skeleton.joints[1].offset = Vec3(0, 0, 0.9);
  for (int f = 0; f < floor.frame_count(); ++f) floor.root_offsets[static_cast<size_t>(f) * 3 + 2] = 0.0f;
  const std::vector<rt::V3> offsets = rest_offsets(floor);
  const FloorRoot r = detect_floor_root(floor, offsets);
  const int J = floor.skeleton.size();
  std::vector<float> out(static_cast<size_t>(J) * 4, 0.f);
  for (int j = 0; j < J; ++j) out[static_cast<size_t>(4 * j)] = 1;
  const rt::Q4 pitch{std::cos(0.05f), 0, std::sin(0.05f), 0};
  const rt::Q4 pelvis_rot = rt::mul(rt::yaw_q(0.7f), pitch);
  const rt::V3 root = place_floor_root(r, offsets, pelvis_rot, rt::V3{3, 4, 0.92f}, 0.0f, out.data());
  CHECK_NEAR(root.x, 3.0, 1e-5);
  CHECK_NEAR(root.y, 4.0, 1e-5);
  CHECK_NEAR(root.z, 0.02, 1e-5);
  const rt::Q4 r0 = rt::load_q(out.data());
  const rt::V3 fwd = rt::rotate(r0, rt::V3{1, 0, 0});
  CHECK_NEAR(std::atan2(fwd.y, fwd.x), 0.7, 1e-5);  // joint 0 turned with the heading
  CHECK_NEAR(fwd.z, 0.0, 1e-5);                     // and upright
  // The body is unchanged: joint 0 x the first chain joint = the pelvis.
  const rt::Q4 pelvis = rt::mul(r0, rt::load_q(&out[4]));
  CHECK_NEAR(std::abs(pelvis.w * pelvis_rot.w + pelvis.x * pelvis_rot.x + pelvis.y * pelvis_rot.y + pelvis.z * pelvis_rot.z),
             1.0, 1e-5);
}

TEST(floor_root_with_two_joints_above_the_pelvis_keeps_the_body) {
  // root -> mid -> pelvis (two legs, spine): the pelvis is joint 2.
  LibraryMotion mo;
  mo.fps = 30;
  mo.skeleton = mp_test::stick_figure_skeleton({Vec3(0, 0, 0.5)}, Vec3(0, 0, 0.4));
  const int J = mo.skeleton.size();
  CHECK(mo.skeleton.pelvis() == 2);
  const int F = 8;
  mo.rotations.assign(static_cast<size_t>(F) * J * 4, 0.f);
  for (size_t i = 0; i < mo.rotations.size(); i += 4) mo.rotations[i] = 1;
  mo.root_offsets.assign(static_cast<size_t>(F) * 3, 0.f);
  const std::vector<rt::V3> offsets = rest_offsets(mo);
  const FloorRoot r = detect_floor_root(mo, offsets);
  CHECK(r.active && r.chain.size() == 2);
  std::vector<float> out(static_cast<size_t>(J) * 4, 0.f);
  for (int j = 0; j < J; ++j) out[static_cast<size_t>(4 * j)] = 1;
  const rt::Q4 tilt{std::cos(0.1f), std::sin(0.1f), 0, 0};
  rt::store_q(tilt, &out[8]);  // the pelvis leans on the second chain joint
  const rt::Q4 pelvis_rot = rt::mul(rt::yaw_q(-1.2f), tilt);
  const rt::V3 pelvis_pos{1, 2, 0.95f};
  const rt::V3 root = place_floor_root(r, offsets, pelvis_rot, pelvis_pos, 0.0f, out.data());
  // Forward kinematics of the output puts the pelvis back where it was.
  const rt::Q4 r0 = rt::load_q(out.data()), q1 = rt::load_q(&out[4]), q2 = rt::load_q(&out[8]);
  const rt::Q4 pelvis = rt::mul(rt::mul(r0, q1), q2);
  CHECK_NEAR(std::abs(pelvis.w * pelvis_rot.w + pelvis.x * pelvis_rot.x + pelvis.y * pelvis_rot.y + pelvis.z * pelvis_rot.z),
             1.0, 1e-5);
  const rt::V3 p = root + rt::rotate(r0, offsets[1]) + rt::rotate(rt::mul(r0, q1), offsets[2]);
  CHECK_NEAR(p.x, 1.0, 1e-5);
  CHECK_NEAR(p.y, 2.0, 1e-5);
  CHECK_NEAR(p.z, 0.95, 1e-5);
  const rt::V3 fwd = rt::rotate(r0, rt::V3{1, 0, 0});
  CHECK_NEAR(std::atan2(fwd.y, fwd.x), -1.2, 1e-4);
  CHECK(rt::length(rt::V3{root.x - 1, root.y - 2, 0}) < 0.05f);  // near the ground projection
}

// One connection of a straight walk whose pelvis heading sways by `sway` rad
// at 1 Hz on top of a steady turn of `rate` rad/s; frames 0..F-1 at 30 fps.
static Library swaying_walk(int F, double sway, double rate) {
  Library lib;
  lib.motion.fps = 30;
  lib.motion.skeleton.joints.resize(1);
  lib.motion.rotations.assign(static_cast<size_t>(F) * 4, 0.f);
  Patch p;
  Connection c;
  c.first_sample = 0;
  c.sample_count = F;
  for (int f = 0; f < F; ++f) {
    const double t = f / 30.0;
    RootSample s;
    s.frame = f;
    s.yaw = static_cast<float>(std::remainder(rate * t + sway * std::sin(2 * M_PI * t), 2 * M_PI));
    p.samples.push_back(s);
  }
  p.connections.push_back(c);
  lib.patches.push_back(p);
  return lib;
}

TEST(floor_root_heading_correction_removes_the_sway_without_lag) {
  const int F = 300;
  const std::vector<float> c = heading_corrections(swaying_walk(F, 0.15, 1.0));
  CHECK(c.size() == static_cast<size_t>(F));
  double worst = 0, worst_end = 0;
  for (int f = 0; f < F; ++f) {
    const double sway = 0.15 * std::sin(2 * M_PI * f / 30.0);
    const double left = std::abs(c[static_cast<size_t>(f)] + sway);  // heading + correction - steady turn
    (f >= 40 && f < F - 40 ? worst : worst_end) = std::max(f >= 40 && f < F - 40 ? worst : worst_end, left);
  }
  CHECK(worst < 0.15 * 0.15);     // the 1 Hz sway attenuated to < 15 %, the 1 rad/s turn unlagged
  CHECK(worst_end < 0.15);  // near a run's ends (one-sided window) never more sway than unsmoothed, no lag
  // No step links frame 149 to 150 (a run boundary): each half is smoothed alone.
  Library split = swaying_walk(F, 0.0, 1.0);
  split.patches[0].samples[150].frame = 151;
  for (float v : heading_corrections(split)) CHECK(std::abs(v) < 1e-4f);  // a steady turn needs no correction
}
