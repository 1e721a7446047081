// Unit tests of the BVH reader and writer: one test per malformed-input case
// (each asserting that the message names the source and the line), the
// lenient-but-valid syntax real exporters produce, and write -> read round trips.
#include <charconv>
#include <cmath>
#include <cstring>
#include <random>
#include <vector>
#include <cstdio>
#include <filesystem>
#include <string>
#include <unistd.h>

#include "bvh_two_joints.h"
#include "check.h"
#include "common/error.h"
#include "io/bvh.h"
#include "io/bvh_files.h"
#include "mocap_dir.h"
#include "motion/quat.h"

using namespace mp;

namespace {

// Line numbers below refer to this text (1-based; 1-16 in bvh_two_joints.h).
const std::string kGood = mp_test::kTwoJointHierarchy +
    "Frames: 2\n"                                                               // 17
    "Frame Time: 0.033333\n"                                                    // 18
    "1 2 3 10 20 30 5 6 7\n"                                                    // 19
    "1.5 2.5 3.5 11 21 31 5 6 7\n";                                             // 20

std::string replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  if (at == std::string::npos) {
    std::fprintf(stderr, "test setup: '%s' not in text\n", from.c_str());
    std::abort();
  }
  return text.replace(at, from.size(), to);
}

Database parse(const std::string& text, const BvhOptions& o = {}) { return parse_bvh(text, "t.bvh", o); }

// The error message must start with "t.bvh:LINE:" and contain `what`.
void expect_error(const std::string& text, int line, const std::string& what, const char* file, int at) {
  try {
    parse(text);
    mp_test::report(file, at, "no error for malformed input (expected '" + what + "')");
  } catch (const Error& e) {
    const std::string msg = e.what();
    const std::string prefix = "t.bvh:" + std::to_string(line) + ":";
    if (msg.rfind(prefix, 0) != 0) mp_test::report(file, at, "message '" + msg + "' does not start with '" + prefix + "'");
    if (msg.find(what) == std::string::npos) mp_test::report(file, at, "message '" + msg + "' lacks '" + what + "'");
  }
}
#define EXPECT_ERROR(text, line, what) expect_error(text, line, what, __FILE__, __LINE__)

double quat_angle(const double* a, const double* b) { return rotation_angle_between(load_quat(a), load_quat(b)); }

}  // namespace

TEST(good_file_parses) {
  const Database db = parse(kGood);
  CHECK(db.joint_count() == 2);
  CHECK(db.frame_count() == 2);
  CHECK_NEAR(db.fps, 1 / 0.033333, 1e-9);
  CHECK(db.skeleton.joints[1].has_end_site);
  CHECK_NEAR(db.skeleton.joints[1].end_site.y(), 5, 0);
  CHECK(db.takes.size() == 1 && db.takes[0].source == "t.bvh");
  CHECK_NEAR(db.translation(1, 0)[0], 1.5, 0);
  CHECK_NEAR(db.translation(1, 1)[1], 10, 0);  // no position channels: OFFSET
  // Zrotation Xrotation Yrotation read left to right = Rz * Rx * Ry (degrees).
  const int order[3] = {2, 0, 1};
  const double deg = M_PI / 180;
  const double a[3] = {10 * deg, 20 * deg, 30 * deg};
  double q[4];
  store_quat(quat_from_euler(order, a), q);
  CHECK(quat_angle(db.rotation(0, 0), q) < 1e-12);
}

TEST(scale_multiplies_lengths_only) {
  BvhOptions o;
  o.scale = 0.01;
  const Database db = parse(kGood, o);
  CHECK_NEAR(db.skeleton.joints[1].offset.y(), 0.1, 1e-15);
  CHECK_NEAR(db.skeleton.joints[1].end_site.y(), 0.05, 1e-15);
  CHECK_NEAR(db.translation(0, 0)[2], 0.03, 1e-15);
  CHECK(quat_angle(db.rotation(0, 1), parse(kGood).rotation(0, 1)) == 0.0);
  o.scale = 0.0;
  CHECK_THROWS(parse(kGood, o), "scale");
}

// ---- malformed input: one test per case -----------------------------------

TEST(error_truncated_motion) {
  std::string t = kGood;
  t = t.substr(0, t.find("1.5 2.5"));  // second frame line missing
  EXPECT_ERROR(t, 20, "truncated MOTION section");
  // Cut inside the hierarchy, and before the frame header.
  EXPECT_ERROR(std::string(kGood).substr(0, std::string(kGood).find("\t}\n}\n")), 14, "unexpected end of file");
  EXPECT_ERROR(std::string(kGood).substr(0, std::string(kGood).find("Frames")), 17, "expected 'Frames:'");
  EXPECT_ERROR(std::string(kGood).substr(0, std::string(kGood).find("MOTION")), 16, "truncated file");
}

TEST(error_wrong_value_count) {
  EXPECT_ERROR(replace(kGood, "1.5 2.5 3.5 11 21 31 5 6 7", "1.5 2.5 3.5 11 21 31 5 6"), 20, "expected 9 values");
  EXPECT_ERROR(replace(kGood, "1 2 3 10 20 30 5 6 7", "1 2 3 10 20 30 5 6 7 8"), 19, "found 10");
}

TEST(error_non_numeric) {
  EXPECT_ERROR(replace(kGood, "1 2 3 10", "1 2 abc 10"), 19, "'abc'");
  EXPECT_ERROR(replace(kGood, "1 2 3 10", "1 2 3,5 10"), 19, "'3,5'");  // locale-style decimal comma
  EXPECT_ERROR(replace(kGood, "OFFSET 0 10 0", "OFFSET 0 ten 0"), 8, "OFFSET y");
  EXPECT_ERROR(replace(kGood, "Frames: 2", "Frames: two"), 17, "frame count");
}

TEST(error_nan_and_inf) {
  EXPECT_ERROR(replace(kGood, "1.5 2.5", "nan 2.5"), 20, "finite");
  EXPECT_ERROR(replace(kGood, "1.5 2.5", "1.5 inf"), 20, "finite");
  EXPECT_ERROR(replace(kGood, "1.5 2.5", "1.5 -INF"), 20, "finite");
  EXPECT_ERROR(replace(kGood, "1.5 2.5", "1.5 1e999"), 20, "finite");  // overflows to inf
  EXPECT_ERROR(replace(kGood, "OFFSET 0 5 0", "OFFSET 0 NaN 0"), 12, "finite");
  EXPECT_ERROR(replace(kGood, "0.033333", "inf"), 18, "frame time");
}

TEST(error_unknown_channel) {
  EXPECT_ERROR(replace(kGood, "CHANNELS 3 Zrotation", "CHANNELS 3 Wrotation"), 9, "unknown channel 'Wrotation'");
  EXPECT_ERROR(replace(kGood, "CHANNELS 3 Zrotation Xrotation", "CHANNELS 3 Zrotation Zrotation"), 9, "repeated");
  EXPECT_ERROR(replace(kGood, "CHANNELS 3", "CHANNELS 7"), 9, "channel count");
}

TEST(error_duplicate_joint_names) {
  EXPECT_ERROR(replace(kGood, "JOINT Spine", "JOINT Hips"), 6, "duplicate joint name 'Hips'");
}

TEST(error_frames_mismatch_both_ways) {
  EXPECT_ERROR(replace(kGood, "Frames: 2", "Frames: 3"), 21, "only 2 frame lines");
  EXPECT_ERROR(replace(kGood, "Frames: 2", "Frames: 1"), 20, "more motion data follows");
  EXPECT_ERROR(replace(kGood, "Frames: 2", "Frames: 1.5"), 17, "non-negative integer");
  EXPECT_ERROR(replace(kGood, "Frames: 2", "Frames: -2"), 17, "non-negative integer");
}

TEST(error_frame_time_zero_or_negative) {
  EXPECT_ERROR(replace(kGood, "0.033333", "0"), 18, "frame time must be positive");
  EXPECT_ERROR(replace(kGood, "0.033333", "-0.01"), 18, "frame time must be positive");
}

TEST(error_empty_hierarchy) {
  EXPECT_ERROR("HIERARCHY\nMOTION\nFrames: 1\nFrame Time: 0.1\n\n", 2, "empty hierarchy");
  EXPECT_ERROR("HIERARCHY\n", 2, "empty hierarchy");
  EXPECT_ERROR("", 1, "expected 'HIERARCHY'");
  EXPECT_ERROR("HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION\nFrames: 0\nFrame Time: 0.1\n", 8,
               "no frames");
}

TEST(error_unbalanced_braces) {
  // One '}' too few: MOTION ends up inside the root joint.
  EXPECT_ERROR(replace(kGood, "\t}\n}\n", "\t}\n"), 15, "unbalanced braces");
  // One '}' too many.
  EXPECT_ERROR(replace(kGood, "\t}\n}\n", "\t}\n}\n}\n"), 16, "unbalanced braces");
  // A '{' missing after JOINT.
  EXPECT_ERROR(replace(kGood, "\tJOINT Spine\n\t{\n", "\tJOINT Spine\n"), 7, "expected '{'");
}

TEST(error_other_structure) {
  EXPECT_ERROR(replace(kGood, "Frame Time: 0.033333", "Frame Time: 0.033333 1 2"), 18, "after the frame time");
  EXPECT_ERROR(replace(kGood, "\tJOINT Spine\n", "\tJOINT\n"), 6, "JOINT without a name");
  EXPECT_ERROR(replace(kGood, "MOTION\n", "ROOT Other\n"), 16, "second ROOT");
}

TEST(error_in_parallel_chunks_names_earliest_line) {
  // Many frames, several threads, two bad lines: the first one is reported.
  std::string t = replace(kGood, "Frames: 2", "Frames: 6000");
  t = t.substr(0, t.find("1 2 3 10"));
  for (int f = 0; f < 6000; ++f) t += f == 3000 ? "1 2 x 4 5 6 7 8 9\n" : f == 5000 ? "1 2\n" : "1 2 3 4 5 6 7 8 9\n";
  BvhOptions o;
  o.threads = 4;
  try {
    parse(t, o);
    CHECK(false);
  } catch (const Error& e) {
    CHECK(std::string(e.what()).rfind("t.bvh:3019:", 0) == 0);
  }
}

TEST(no_huge_allocation_from_frames_header) {
  // A lying header must not make the reader reserve gigabytes.
  EXPECT_ERROR(replace(kGood, "Frames: 2", "Frames: 999999999"), 21, "truncated MOTION");
}

// ---- valid syntax variants -------------------------------------------------

TEST(numbers_are_bit_identical_to_from_chars) {
  // The reader's fast decimal path must give exactly what from_chars gives,
  // for every spelling: short and long mantissas, exponents, signs, zeros.
  std::mt19937_64 rng(3);
  std::vector<std::string> words;
  const char* fixed[] = {"0", "-0", "+0", "0.0", "-0.000", "5.", ".5", "-.25", "123456789012345", "1234567890123456",
                         "0.1", "0.30000000000000004", "-105.214226", "9007199254740993", "1e-320", "4.9e-324",
                         "1.7976931348623157e308", "000012.50", "0.000000000000000000001", "99999999999999.9"};
  for (const char* w : fixed) words.push_back(w);
  for (int i = 0; i < 3000; ++i) {
    const int digits = 1 + static_cast<int>(rng() % 19), point = static_cast<int>(rng() % (digits + 1));
    std::string w = rng() % 2 ? "-" : "";
    for (int d = 0; d < digits; ++d) {
      if (d == point) w += '.';
      w += static_cast<char>('0' + rng() % 10);
    }
    if (rng() % 8 == 0) w += "e" + std::to_string(static_cast<int>(rng() % 40) - 20);
    words.push_back(w);
  }
  while (words.size() % 3) words.push_back("1");
  std::string t = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n}\nMOTION\nFrames: " +
                  std::to_string(words.size() / 3) + "\nFrame Time: 0.1\n";
  for (size_t i = 0; i < words.size(); i += 3) t += words[i] + " " + words[i + 1] + " " + words[i + 2] + "\n";
  const Database db = parse(t);
  int mismatches = 0;
  for (size_t i = 0; i < words.size(); ++i) {
    const std::string& w = words[i];
    const char* b = w.data() + (w[0] == '+' ? 1 : 0);
    double expect = 0;
    std::from_chars(b, w.data() + w.size(), expect);
    const double got = db.translation(static_cast<int>(i / 3), 0)[i % 3];
    if (std::memcmp(&got, &expect, sizeof got) != 0 && ++mismatches < 5) {
      mp_test::report(__FILE__, __LINE__, "'" + w + "' read as " + std::to_string(got));
    }
  }
  CHECK(mismatches == 0);
  EXPECT_ERROR(replace(kGood, "1.5 2.5", "1.5 +-2.5"), 20, "'+-2.5'");
  EXPECT_ERROR(replace(kGood, "1.5 2.5", "1.5 -"), 20, "'-'");
  EXPECT_ERROR(replace(kGood, "1.5 2.5", "1.5 ."), 20, "'.'");
  EXPECT_ERROR(replace(kGood, "1.5 2.5", "1.5 1.2.3"), 20, "'1.2.3'");
}

TEST(crlf_tabs_blank_lines_exponents) {
  std::string t;
  for (char c : std::string(kGood)) {
    if (c == '\n') t += "\r\n";
    else t += c;
  }
  t = replace(t, "\tOFFSET 0 0 0", "  \t OFFSET\t0   0 \t 0  ");
  t = replace(t, "MOTION\r\n", "\r\nMOTION\r\n\r\n");
  t = replace(t, "1.5 2.5 3.5", "1.5e0\t+2.5E+00  3500e-3");
  t += "\r\n\r\n   \r\n";  // trailing blank lines
  const Database a = parse(t), b = parse(kGood);
  CHECK(a.rotations == b.rotations);
  CHECK(a.translations == b.translations);
  CHECK(a.skeleton.joints[0].name == "Hips");
  // A byte-order mark is skipped.
  CHECK(parse("\xEF\xBB\xBF" + std::string(kGood)).frame_count() == 2);
}

TEST(joint_names_with_spaces_and_lowercase_keywords) {
  std::string t = replace(kGood, "JOINT Spine", "joint Spine Lower");
  t = replace(t, "End Site", "end site");
  const Database db = parse(t);
  CHECK(db.skeleton.joints[1].name == "Spine Lower");
}

TEST(position_channels_on_non_root_joints) {
  const std::string t = replace(replace(kGood, "CHANNELS 3 Zrotation", "CHANNELS 4 Yposition Zrotation"),
                                "5 6 7\n1.5", "2 5 6 7\n1.5");
  // Line 20 still has 9 values: fix it too.
  const std::string text = replace(t, "11 21 31 5 6 7", "11 21 31 -3 5 6 7");
  BvhOptions o;
  const Database rep = parse(text, o);
  CHECK_NEAR(rep.translation(0, 1)[1], 2, 0);   // replace: channel is the translation
  CHECK_NEAR(rep.translation(1, 1)[1], -3, 0);
  CHECK_NEAR(rep.translation(0, 1)[0], 0, 0);   // other axes keep OFFSET
  o.position_mode = PositionMode::Add;
  const Database add = parse(text, o);
  CHECK_NEAR(add.translation(0, 1)[1], 12, 0);  // add: OFFSET 10 + 2
  CHECK_NEAR(add.translation(1, 1)[1], 7, 0);
  CHECK(add.position_mode == PositionMode::Add);
  // Position channels in any order, rotations in any order.
  const Database odd = parse(replace(kGood, "Xposition Yposition Zposition Zrotation Xrotation Yrotation",
                                     "Yrotation Zposition Xrotation Xposition Zrotation Yposition"));
  CHECK_NEAR(odd.translation(0, 0)[2], 2, 0);
  CHECK_NEAR(odd.translation(0, 0)[0], 10, 0);
  CHECK_NEAR(odd.translation(0, 0)[1], 30, 0);
}

// ---- writer ----------------------------------------------------------------

void check_round_trip(const Database& a, const Database& b, double pos_tol) {
  CHECK(a.skeleton.same_topology(b.skeleton));
  CHECK(a.frame_count() == b.frame_count());
  CHECK_NEAR(a.fps, b.fps, 1e-9 * a.fps);
  CHECK(a.position_mode == b.position_mode);
  double worst_rot = 0, worst_pos = 0;
  for (int f = 0; f < a.frame_count(); ++f) {
    for (int j = 0; j < a.joint_count(); ++j) {
      worst_rot = std::max(worst_rot, quat_angle(a.rotation(f, j), b.rotation(f, j)));
      for (int i = 0; i < 3; ++i) worst_pos = std::max(worst_pos, std::abs(a.translation(f, j)[i] - b.translation(f, j)[i]));
    }
  }
  for (int j = 0; j < a.joint_count(); ++j) {
    CHECK((a.skeleton.joints[j].offset - b.skeleton.joints[j].offset).norm() <= pos_tol);
    CHECK(a.skeleton.joints[j].has_end_site == b.skeleton.joints[j].has_end_site);
  }
  CHECK(worst_rot < 1e-9);
  CHECK(worst_pos <= pos_tol);
}

TEST(writer_round_trip_small) {
  const std::string t = replace(replace(replace(kGood, "CHANNELS 3 Zrotation", "CHANNELS 4 Yposition Zrotation"),
                                        "5 6 7\n1.5", "2 5 6 7\n1.5"),
                                "11 21 31 5 6 7", "11 21 31 -3 5 6 7");
  for (PositionMode mode : {PositionMode::Replace, PositionMode::Add}) {
    BvhOptions o;
    o.position_mode = mode;
    o.scale = 0.01;
    const Database a = parse(t, o);
    const std::string text = format_bvh(a, 0, a.frame_count(), 0.01);
    const Database b = parse(text, o);
    check_round_trip(a, b, 1e-12);
  }
}

TEST(writer_round_trip_gimbal_and_big_angles) {
  std::string t = replace(kGood, "10 20 30 5 6 7", "170 90 -179 0 -90 45");
  const Database a = parse(t);
  const Database b = parse(format_bvh(a, 0, a.frame_count()));
  check_round_trip(a, b, 1e-12);
}

TEST(writer_atomic_file_and_take_selection) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("mp_test_bvh_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  Database db = parse(kGood);
  db.append(parse_bvh(kGood, "second.bvh"));
  const std::string path = (dir / "take1.bvh").string();
  write_bvh(db, path, 1);
  const Database back = read_bvh(path);
  CHECK(back.frame_count() == 2);
  CHECK(back.takes[0].source == path);
  CHECK_THROWS(write_bvh(db, path, 5), "take index");
  CHECK_THROWS(format_bvh(db, 3, 2), "out of bounds");
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file() ? 1 : 0;
  CHECK(files == 1);  // no temporary left behind
  fs::remove_all(dir);
}

// ---- real files (skipped when the shared mocap is missing) -----------------

TEST(real_files_read_and_round_trip) {
  namespace fs = std::filesystem;
  const std::string root = mocap_dir();
  if (!have_mocap_file("bandai_namco/dataset-1/dataset-1_walk_normal_002.bvh")) return;
  const char* files[] = {
      "bandai_namco/dataset-1/dataset-1_walk_normal_002.bvh", "cmu_iclone_dragonforged/002_03.bvh",
      "cmu_3dsmax_bvh11/131_01.bvh", "sfu_motionviewer/HopOverObstacle001.bvh",
      "cmu_daz_creativeinquiry/05_20-daz.bvh", "pymo_sample/AV_8Walk_Meredith_HVHA_Rep1.bvh"};
  for (const char* rel : files) {
    const std::string path = root + "/" + rel;
    if (!fs::exists(path)) continue;
    const Database a = read_bvh(path);
    a.validate();
    const Database b = parse_bvh(format_bvh(a, 0, a.frame_count()), "rt");
    check_round_trip(a, b, 1e-9);
    // One thread and many threads read the same numbers.
    BvhOptions one;
    one.threads = 1;
    CHECK(read_bvh(path, one).rotations == a.rotations);
  }
  // Several takes of one skeleton load as one database; different skeletons fail.
  const Database many = load_bvh_files({root + "/" + files[0], root + "/bandai_namco/dataset-1/dataset-1_run_normal_001.bvh"});
  CHECK(many.takes.size() == 2 && many.takes[1].first_frame == 31 && many.frame_count() == 31 + 24);
  CHECK_THROWS(load_bvh_files({root + "/" + files[0], root + "/" + files[2]}), "skeleton differs");
  LoadOptions lo;
  lo.target_fps = 30;
  const Database r = load_bvh_files({root + "/" + files[2], root + "/cmu_3dsmax_bvh11/131_02.bvh"}, lo);
  CHECK(r.fps == 30 && r.takes.size() == 2);
  CHECK(r.takes[0].frame_count == (994 - 1) / 4 + 1);
}
