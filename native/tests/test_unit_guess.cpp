// The unit / up-axis / position-rule guesser (io/unit_guess.h) on a
// hand-made figure with known proportions, and on shared captures whose
// units their sources document.
#include "check.h"
#include "common/error.h"
#include "io/bvh.h"
#include "io/unit_guess.h"
#include "mocap_dir.h"

using namespace mp;

namespace {

// Thigh and shin 40 units each, pelvis 88 units up, the feet on the floor.
std::string figure(double pelvis_y, double hip_drop = 0.0) {
  auto leg = [&](const char* side, double x) {
    return std::string("  JOINT ") + side + "Thigh\n  {\n    OFFSET " + std::to_string(x) + " " +
           std::to_string(-hip_drop) + " 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    JOINT " + side +
           "Shin\n    {\n      OFFSET 0 -40 0\n      CHANNELS 3 Zrotation Xrotation Yrotation\n      JOINT " + side +
           "Foot\n      {\n        OFFSET 0 -40 0\n        CHANNELS 3 Zrotation Xrotation Yrotation\n"
           "        End Site\n        {\n          OFFSET 0 -5 10\n        }\n      }\n    }\n  }\n";
  };
  std::string spine =
      "  JOINT Spine\n  {\n    OFFSET 0 20 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    JOINT Chest\n    {\n"
      "      OFFSET 0 20 0\n      CHANNELS 3 Zrotation Xrotation Yrotation\n      JOINT Neck\n      {\n"
      "        OFFSET 0 15 0\n        CHANNELS 3 Zrotation Xrotation Yrotation\n        End Site\n        {\n"
      "          OFFSET 0 20 0\n        }\n      }\n    }\n  }\n";
  std::string frame = "0 " + std::to_string(pelvis_y + hip_drop) + " 0";
  for (int i = 0; i < 30; ++i) frame += " 0";  // root rotation, then 9 joints x 3
  return "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
         "Yrotation\n" + leg("Left", 10) + leg("Right", -10) + spine + "}\nMOTION\nFrames: 2\nFrame Time: 0.0333333\n" +
         frame + "\n" + frame + "\n";
}

}  // namespace

TEST(figure_in_centimetres_snaps_to_cm) {
  const UnitGuess g = guess_units(parse_bvh(figure(88.0), "figure.bvh"));
  CHECK(g.unit == "cm");
  CHECK_NEAR(g.scale, 0.01, 1e-15);
  CHECK(g.up_axis == 1 && g.up_sign == 1);
  CHECK(g.position_mode == PositionMode::Replace);
  CHECK_NEAR(g.measures.at(0).file_units, 80.0, 1e-9);  // thigh + shin
  CHECK_NEAR(g.measures.at(1).file_units, 80.0, 1e-9);  // pelvis over the lowest foot joint
}

TEST(figure_in_odd_units_is_estimated) {
  BvhOptions o;
  o.scale = 0.01 / 0.037;  // the same figure written in units of 0.037 m
  const UnitGuess g = guess_units(parse_bvh(figure(88.0), "odd.bvh", o));
  CHECK(g.unit.empty());
  CHECK(std::abs(g.scale / 0.037 - 1.0) < 0.1);
}

TEST(implausible_bodies_name_the_file) {
  CHECK_THROWS(guess_units(parse_bvh(figure(88.0, 100.0), "tall_hips.bvh")), "tall_hips.bvh");
  CHECK_THROWS(guess_units(parse_bvh(figure(88.0, 100.0), "tall_hips.bvh")), "--scale");
}

TEST(z_up_turns_back_to_y_up) {
  Database db = parse_bvh(figure(88.0), "figure.bvh");
  Database z = db;
  make_y_up(z, 2, -1);  // turns +Y into +Z: now a Z-up file
  const UnitGuess g = guess_units(z);
  CHECK(!(g.up_axis == 1 && g.up_sign == 1));
  make_y_up(z, g.up_axis, g.up_sign);
  std::vector<double> a(static_cast<size_t>(db.joint_count()) * 3), b(a.size());
  forward_kinematics(db, 0, false, a.data(), nullptr);
  forward_kinematics(z, 0, false, b.data(), nullptr);
  double worst = 0.0;
  for (size_t i = 0; i < a.size(); ++i) worst = std::max(worst, std::abs(a[i] - b[i]));
  CHECK(worst < 1e-9);
}

TEST(position_mode_round_trip) {
  Database db = parse_bvh(figure(88.0), "figure.bvh");
  Database add = db;
  set_position_mode(add, PositionMode::Add);
  CHECK(add.position_mode == PositionMode::Add);
  set_position_mode(add, PositionMode::Replace);
  CHECK(add.translations == db.translations);
}

TEST(shared_captures_get_their_documented_units) {
  const struct {
    const char* file;
    double metres;
    PositionMode rule;
  } cases[] = {
      {"cmu_motionbuilder_fairmotion/01_01.bvh", 0.0254 / 0.45, PositionMode::Replace},
      {"sfu_motionviewer/HopOverObstacle001.bvh", 0.0254, PositionMode::Replace},
      {"cmu_iclone_dragonforged/001_14.bvh", 0.01, PositionMode::Add},
  };
  for (const auto& c : cases) {
    if (!have_mocap_file(c.file)) continue;
    const UnitGuess g = guess_units(read_bvh(mocap_dir() + "/" + c.file));
    CHECK_NEAR(g.scale, c.metres, 1e-15);
    CHECK(g.position_mode == c.rule);
  }
}
