// Bounds and text-encoding cases of the BVH reader (issue #18): sizes are
// bounded before allocation, frame times and resampling rates are checked,
// many sibling joints parse in linear time, and text that is not UTF-8 or
// uses old Mac line ends gives a clear mp::Error (or reads) with file and line.
#include <cmath>
#include <string>

#include "check.h"
#include "common/error.h"
#include "common/limits.h"
#include "io/bvh.h"
#include "io/bvh_files.h"

using namespace mp;

namespace {

// A root with `siblings` children, `frames` frames of zeros.
std::string flat_skeleton(int siblings, int frames, const std::string& first_child = "J0") {
  std::string t = "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n";
  for (int j = 0; j < siblings; ++j)
    t += "JOINT " + (j == 0 ? first_child : "J" + std::to_string(j)) + "\n{\nOFFSET 0 1 0\nCHANNELS 0\n}\n";
  t += "}\nMOTION\nFrames: " + std::to_string(frames) + "\nFrame Time: 0.04\n";
  for (int f = 0; f < frames; ++f) t += "0 0 0\n";
  return t;
}

const std::string kTwoFrames = flat_skeleton(1, 2);

std::string with_frame_time(const std::string& value) {
  std::string t = kTwoFrames;
  return t.replace(t.find("0.04"), 4, value);
}

}  // namespace

TEST(many_sibling_joints_parse) {
  // 60,000 siblings: the duplicate-name check was a linear scan per joint
  // (quadratic: 40,000 siblings took 26 s in the issue); with a set the
  // whole parse is linear.
  const Database db = parse_bvh(flat_skeleton(60000, 2), "wide.bvh");
  CHECK(db.joint_count() == 60001);
  CHECK(db.skeleton.joints[60000].name == "J59999");
  CHECK_THROWS(parse_bvh(flat_skeleton(3, 1, "J2"), "dup.bvh"), "dup.bvh:");
}

TEST(joint_count_is_bounded) {
  CHECK_THROWS(parse_bvh(flat_skeleton(static_cast<int>(limits::kMaxJoints), 1), "huge.bvh"),
               "more than 65536 joints");
}

TEST(frames_times_joints_is_bounded) {
  // 10,000 joints without channels x 7,000 frames: 70 M joint poses (3.9 GB)
  // from a file of 0.3 MB; refused before anything is allocated.
  std::string t = flat_skeleton(9999, 7000);
  CHECK_THROWS(parse_bvh(t, "wide.bvh"), "joint poses, more than the limit");
}

TEST(frame_time_range) {
  CHECK_THROWS(parse_bvh(with_frame_time("1e300"), "t.bvh"), "t.bvh:14: frame time 1e+300 s is outside");
  CHECK_THROWS(parse_bvh(with_frame_time("20"), "t.bvh"), "outside 0.0001 .. 10 s");
  CHECK_THROWS(parse_bvh(with_frame_time("0.00001"), "t.bvh"), "outside");
  CHECK(parse_bvh(with_frame_time("10"), "t.bvh").fps == 0.1);
  CHECK(parse_bvh(with_frame_time("0.0001"), "t.bvh").frame_count() == 2);
}

TEST(resample_rate_is_checked_and_bounded) {
  const Database db = parse_bvh(kTwoFrames, "t.bvh");
  CHECK_THROWS(resample(db, 1e9), "at most 10000 fps");
  CHECK_THROWS(resample(db, -1), "must be positive and at most");
  CHECK_THROWS(resample(db, std::nan("")), "must be positive and at most");
  CHECK(resample(db, 10000).frame_count() == 401);
  // 2,000 frames of 100 joints at 25 fps -> 10,000 fps: 80 M joint poses,
  // refused before allocating.
  const Database wide = parse_bvh(flat_skeleton(99, 2000), "wide.bvh");
  CHECK_THROWS(resample(wide, 10000), "wide.bvh resampled to");
}

TEST(load_files_target_fps_is_checked) {
  const std::string path = std::string(MP_SOURCE_DIR) + "/tests/data/good_two_joints.bvh";
  for (double fps : {std::nan(""), -1.0, 1e9}) {
    LoadOptions o;
    o.target_fps = fps;
    CHECK_THROWS(load_bvh_files({path}, o), "target frame rate");
  }
  LoadOptions o;
  o.target_fps = 0;
  CHECK(load_bvh_files({path}, o).frame_count() > 0);
}

TEST(non_utf8_names_and_utf16_text) {
  // Latin-1 "Hüfte": a clear error with the file and line, never bytes that
  // a Python string cannot hold.
  std::string latin1 = kTwoFrames;
  latin1.replace(latin1.find("J0"), 2, "H\xFC" "fte");
  CHECK_THROWS(parse_bvh(latin1, "latin1.bvh"), "latin1.bvh:6: joint name 'H\\xFCfte' is not UTF-8");
  std::string utf8 = kTwoFrames;
  utf8.replace(utf8.find("J0"), 2, "H\xC3\xBC" "fte");
  CHECK(parse_bvh(utf8, "utf8.bvh").skeleton.joints[1].name == "H\xC3\xBC" "fte");
  std::string utf16 = "\xFF\xFE";
  for (char c : std::string("HIERARCHY\n")) utf16 += std::string(1, c) + '\0';
  CHECK_THROWS(parse_bvh(utf16, "u16.bvh"), "u16.bvh:1: the file is UTF-16");
  CHECK_THROWS(parse_bvh(utf16.substr(2), "u16.bvh"), "NUL bytes");
  // Garbage in a token is shown escaped.
  CHECK_THROWS(parse_bvh("\x80\x81 junk", "g.bvh"), "found '\\x80\\x81'");
}

TEST(cr_only_line_ends_read_like_lf) {
  std::string mac = kTwoFrames;
  for (char& c : mac)
    if (c == '\n') c = '\r';
  const Database db = parse_bvh(mac, "mac.bvh");
  const Database ref = parse_bvh(kTwoFrames, "mac.bvh");
  CHECK(db.skeleton.same_topology(ref.skeleton));
  CHECK(db.rotations == ref.rotations && db.translations == ref.translations);
  // Line numbers count CRs as line ends (line 16 is the last frame line).
  std::string bad = mac;
  bad.replace(bad.rfind("0 0 0"), 5, "0 x 0");
  CHECK_THROWS(parse_bvh(bad, "mac.bvh"), "mac.bvh:16:");
}
