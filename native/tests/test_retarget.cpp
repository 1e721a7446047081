// Retargeting core: names -> roles, identity, two-bone IK, floor, errors.
#include <cmath>

#include "check.h"
#include "common/error.h"
#include "io/bvh.h"
#include "mocap_dir.h"
#include "retarget/retarget.h"

using namespace mp;

TEST(split_names) {
  CHECK(split_joint_name("mixamorig:LeftUpLeg").side == Left);
  CHECK(split_joint_name("mixamorig:LeftUpLeg").base == "upleg");
  CHECK(split_joint_name("thigh.R").side == Right);
  CHECK(split_joint_name("CC_Base_L_Calf").base == "calf");
  CHECK(split_joint_name("lShldr").side == Left);
  CHECK(split_joint_name("lShldr").base == "shldr");
  CHECK(split_joint_name("LHipJoint").base == "hipjoint");
  CHECK(split_joint_name("spine.003").side == -1);
  CHECK(split_joint_name("Toes_L").base == "toes");
}

TEST(roles_and_identity_on_cmu) {
  if (!have_mocap_file("cmu_motionbuilder_creativeinquiry/05_20-mb.bvh")) return;
  BvhOptions o;
  Database db = read_bvh(mocap_dir() + "/cmu_motionbuilder_creativeinquiry/05_20-mb.bvh", o);
  HumanoidMap m = find_humanoid(db.skeleton);
  CHECK(db.skeleton.joints[m.pelvis].name == "Hips");
  CHECK(db.skeleton.joints[m.chest].name == "Spine1");
  CHECK(db.skeleton.joints[m.limb[Left][Thigh]].name == "LeftUpLeg");
  CHECK(db.skeleton.joints[m.limb[Right][UpperArm]].name == "RightArm");
  RetargetTarget t{db.skeleton, m, PositionMode::Replace, &db};
  RetargetOptions opt;
  opt.place_on_floor = false;
  RetargetInfo info;
  Database out = retarget(db, m, t, opt, &info);
  CHECK(out.frame_count() == db.frame_count());
  CHECK_NEAR(info.leg_ratio, 1.0, 1e-12);
  double worst = 0.0;
  for (int f = 0; f < db.frame_count(); f += 7) {
    for (int j = 0; j < db.joint_count(); ++j) {
      worst = std::max(worst, rotation_angle_between(load_quat(out.rotation(f, j)), load_quat(db.rotation(f, j))));
    }
  }
  CHECK(worst < 1e-6);
}

TEST(two_bone_ik_reaches_and_keeps_lengths) {
  const Vec3 hip(0, 1, 0), knee(0, 0.55, 0.05), ankle(0, 0.1, 0.0);
  const Vec3 goal(0.1, 0.2, 0.15);
  Quat du, dl;
  two_bone_ik(hip, knee, ankle, goal, Vec3::UnitX(), &du, &dl);
  const Vec3 new_knee = hip + du * (knee - hip);
  const Vec3 new_ankle = new_knee + dl * (ankle - knee);
  CHECK_NEAR((new_ankle - goal).norm(), 0.0, 1e-9);
  CHECK_NEAR((new_knee - hip).norm(), (knee - hip).norm(), 1e-12);
  CHECK_NEAR((new_ankle - new_knee).norm(), (ankle - knee).norm(), 1e-12);
  // Out of reach: the leg straightens towards the goal.
  two_bone_ik(hip, knee, ankle, Vec3(0, -5, 0), Vec3::UnitX(), &du, &dl);
  const Vec3 k2 = hip + du * (knee - hip), a2 = k2 + dl * (ankle - knee);
  CHECK(std::abs((a2 - hip).normalized().dot(Vec3(0, -1, 0)) - 1.0) < 1e-6);
}

TEST(non_humanoid_error_lists_names) {
  Skeleton s;
  Joint a;
  a.name = "base";
  s.joints.push_back(a);
  Joint b;
  b.name = "arm1";
  b.parent = 0;
  b.offset = Vec3(0, 1, 0);
  s.joints.push_back(b);
  CHECK_THROWS(find_humanoid(s), "found no left thigh");
  CHECK_THROWS(find_humanoid(s), "(base, arm1)");
}
