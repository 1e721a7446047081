#pragma once
// The test suites' synthetic character: a 10-joint stick figure (root,
// pelvis, two hip-knee-toe legs, spine, head; metres, Z up) with a looping
// gait made of rotations about Y. One definition for the runtime and the
// props tests, so their libraries play the same body.
#include <cmath>
#include <cstddef>

#include "library/patch.h"

namespace mp_test {

// `frames` frames of a gait with the given period [frames]; the pelvis pitch
// bob goes on joint `pitch_joint` (0 root, 1 pelvis) and the root height is
// 0.9 m + height_bob * cos(2 phase).
inline mp::LibraryMotion stick_figure_gait(int frames, int period, int pitch_joint, double height_bob) {
  using namespace mp;
  LibraryMotion mo;
  mo.fps = 30;
  auto joint = [&](const char* name, int parent, double x, double y, double z) {
    Joint j;
    j.name = name;
    j.parent = parent;
    j.offset = Vec3(x, y, z);
    mo.skeleton.joints.push_back(j);
  };
  joint("root", -1, 0, 0, 0);
  joint("pelvis", 0, 0, 0, 0);
  joint("hip_l", 1, 0, 0.1, -0.05);
  joint("knee_l", 2, 0, 0, -0.42);
  joint("toe_l", 3, 0.1, 0, -0.42);
  joint("hip_r", 1, 0, -0.1, -0.05);
  joint("knee_r", 5, 0, 0, -0.42);
  joint("toe_r", 6, 0.1, 0, -0.42);
  joint("spine", 1, 0, 0, 0.25);
  joint("head", 8, 0, 0, 0.45);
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
