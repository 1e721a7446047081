#pragma once
// The test suites' synthetic character: a 10-joint stick figure (root,
// pelvis, two hip-knee-toe legs, spine, head; metres, Z up) with a looping
// gait made of rotations about Y. One definition for the runtime and the
// props tests, so their libraries play the same body.
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "library/patch.h"

namespace mp_test {

// The figure's skeleton: root, then `above_pelvis` joints (their offsets)
// between the root and the pelvis, the pelvis at `pelvis_offset`, two
// hip-knee-toe legs, spine and head.
inline mp::Skeleton stick_figure_skeleton(const std::vector<mp::Vec3>& above_pelvis = {},
                                          const mp::Vec3& pelvis_offset = mp::Vec3::Zero()) {
  using namespace mp;
  Skeleton s;
  auto joint = [&](const std::string& name, int parent, const Vec3& offset) {
    Joint j;
    j.name = name;
    j.parent = parent;
    j.offset = offset;
    s.joints.push_back(j);
    return s.size() - 1;
  };
  int top = joint("root", -1, Vec3::Zero());
  for (size_t k = 0; k < above_pelvis.size(); ++k) top = joint("mid" + std::to_string(k), top, above_pelvis[k]);
  const int pelvis = joint("pelvis", top, pelvis_offset);
  for (const char* side : {"l", "r"}) {
    const double y = side[0] == 'l' ? 0.1 : -0.1;
    const int hip = joint(std::string("hip_") + side, pelvis, Vec3(0, y, -0.05));
    const int knee = joint(std::string("knee_") + side, hip, Vec3(0, 0, -0.42));
    joint(std::string("toe_") + side, knee, Vec3(0.1, 0, -0.42));
  }
  const int spine = joint("spine", pelvis, Vec3(0, 0, 0.25));
  joint("head", spine, Vec3(0, 0, 0.45));
  return s;
}

// `frames` frames of a gait with the given period [frames]; the pelvis pitch
// bob goes on joint `pitch_joint` (0 root, 1 pelvis) and the root height is
// 0.9 m + height_bob * cos(2 phase).
inline mp::LibraryMotion stick_figure_gait(int frames, int period, int pitch_joint, double height_bob) {
  using namespace mp;
  LibraryMotion mo;
  mo.fps = 30;
  mo.skeleton = stick_figure_skeleton();
  const int J = mo.skeleton.size();
  const double pi = 3.14159265358979323846;
  auto qy = [](double a, float* q) {  // rotation about Y
    q[0] = static_cast<float>(std::cos(a / 2));
    q[1] = 0;
    q[2] = static_cast<float>(std::sin(a / 2));
    q[3] = 0;
  };
  mo.rotations.assign(static_cast<size_t>(frames) * J * 4, 0.f);
  mo.root_offsets.assign(static_cast<size_t>(frames) * 3, 0.f);
  for (int f = 0; f < frames; ++f) {
    const double ph = 2 * pi * f / period;
    float* r = &mo.rotations[static_cast<size_t>(f) * J * 4];
    for (int j = 0; j < J; ++j) r[4 * j] = 1;
    qy(0.05 * std::sin(2 * ph), r + 4 * pitch_joint);  // pelvis pitch bob
    qy(0.4 * std::sin(ph), r + 4 * 2);                 // hips swing
    qy(0.3 + 0.3 * std::cos(ph), r + 4 * 3);
    qy(-0.4 * std::sin(ph), r + 4 * 5);
    qy(0.3 - 0.3 * std::cos(ph), r + 4 * 6);
    qy(0.1 * std::sin(ph), r + 4 * 8);
    mo.root_offsets[static_cast<size_t>(f) * 3 + 2] = static_cast<float>(0.9 + height_bob * std::cos(2 * ph));
  }
  return mo;
}

}  // namespace mp_test
