// Prop boxes: frame transforms, strict parsing, crossings on a real take.
#include <cmath>
#include <fstream>

#include "check.h"
#include "io/bvh.h"
#include "mocap_dir.h"
#include "props/crossings.h"
#include "props/prop_box.h"
#include "tiles/ground_path.h"

using namespace mp::props;

TEST(box_frame_round_trip) {
  const PropBox b{1.0, -2.0, 0.3, 0.8, 0.5, 0.6, 0.7};
  for (double x : {-1.0, 0.0, 2.5})
    for (double y : {-3.0, 0.4}) {
      const Ground2 q = to_box(b, x, y);
      const Ground2 r = from_box(b, q.x, q.y);
      CHECK_NEAR(r.x, x, 1e-12);
      CHECK_NEAR(r.y, y, 1e-12);
    }
  // The centre maps to the middle of the box frame; +X of the box is the yaw.
  const Ground2 c = to_box(b, 1.0, -2.0);
  CHECK_NEAR(c.x, 0.4, 1e-12);
  CHECK_NEAR(c.y, 0.25, 1e-12);
  const Ground2 ahead = to_box(b, 1.0 + std::cos(0.7), -2.0 + std::sin(0.7));
  CHECK_NEAR(ahead.x, 1.4, 1e-12);
  CHECK_NEAR(ahead.y, 0.25, 1e-12);
  CHECK(in_footprint(b, c));
  CHECK(!in_footprint(b, {-0.01, 0.1}));
}

TEST(parse_box_strict) {
  const PropBox b = parse_box("1,2,0.5,1,1,1,90");
  CHECK_NEAR(b.yaw, M_PI / 2, 1e-12);
  CHECK_THROWS(parse_box("1,2,0.5,1,1,1"), "expected 7");
  CHECK_THROWS(parse_box("1,2,0.5,1,x,1,0"), "not a number");
  CHECK_THROWS(parse_box("1,2,0.5,0,1,1,0"), "sizes must be");
  CHECK_THROWS(parse_box("1,2,nan,1,1,1,0"), "finite");
}

TEST(crossings_of_the_sfu_obstacle) {
  if (!have_mocap_file("sfu_motionviewer/HopOverObstacle001.bvh")) return;
  const std::string path = mocap_dir() + "/sfu_motionviewer/HopOverObstacle001.bvh";
  mp::BvhOptions o;
  o.scale = 0.0254;
  const mp::Database db = mp::resample(mp::read_bvh(path, o), 30.0);
  const mp::GroundPath g = ground_path(db);
  // A 1.2 m deep box around the obstacle near x = 0: the take crosses it three times.
  const PropBox box{0.0, 0.0, 0.2, 1.2, 2.0, 0.4, 0.0};
  const auto crossings = find_box_crossings(db, g, 0, box);
  CHECK(crossings.size() == 6);
  for (size_t i = 0; i < crossings.size(); ++i) {
    CHECK(crossings[i].entering == (i % 2 == 0));
    CHECK(crossings[i].face == 1 || crossings[i].face == 3);
    CHECK(std::abs(crossings[i].x) < 1e-9 || std::abs(crossings[i].x - 1.2) < 1e-9);
  }
  std::vector<RemovedSegment> removed;
  const auto stays = stays_inside(db, crossings, 0, 3, removed);
  CHECK(stays.size() == 3);
  CHECK(removed.empty());
  for (const auto& s : stays) CHECK(s.entry.face != s.exit.face);  // each crossing goes through
}
