#pragma once
// Humanoid roles of a skeleton's joints, found from joint names plus the
// hierarchy. One HumanoidMap per skeleton; the retargeter pairs the roles of
// a source and a target. Roles:
//   pelvis, spine (chain, pelvis excluded .. chest excluded), chest (the
//   joint where the arms branch off), neck (chain, chest .. head, both
//   excluded), head, and per side: clavicle, upper_arm, forearm, hand,
//   thigh, shin, foot, toe.
// Fingers, eyes, twist and helper joints have no role: on a target they keep
// their rest pose relative to their parent.
#include <array>
#include <string>
#include <vector>

#include "motion/skeleton.h"

namespace mp {

enum LimbRole : int { Clavicle, UpperArm, Forearm, Hand, Thigh, Shin, Foot, Toe, kLimbRoleCount };
enum BodySide : int { Left = 0, Right = 1 };

const char* limb_role_name(int role);  // "clavicle", ...
const char* side_name(int side);       // "left", "right"

struct HumanoidMap {
  int pelvis = -1;
  int chest = -1;
  int head = -1;
  std::vector<int> spine;  // parents first
  std::vector<int> neck;   // parents first
  std::array<std::array<int, kLimbRoleCount>, 2> limb{};  // [side][role], -1 = absent
  std::vector<std::string> doubtful;  // human-readable notes naming joints

  HumanoidMap() {
    for (auto& s : limb) s.fill(-1);
  }
  // Every joint that has a role.
  std::vector<int> mapped_joints() const;
};

// Split a joint name into (side, base): namespaces ("mixamorig:", "a|b"),
// vendor prefixes (CC_Base_, joint_, Bip01, DEF-, ORG-) and digits are dropped;
// the side comes from Left/Right/L/R tokens, .L/.R, _l/_r suffixes and l/r
// prefixes before a capital (Daz lThigh). side is -1 when none. base is the
// lower-case concatenation of the remaining tokens ("upleg", "forearm").
struct NameParts {
  int side = -1;
  std::string base;
};
NameParts split_joint_name(const std::string& name);

// Roles from names and hierarchy. Throws mp::Error listing what is missing
// when the skeleton is not humanoid (needs both thighs, shins, feet, and a
// head or a spine end, with a common pelvis).
HumanoidMap find_humanoid(const Skeleton& skeleton);

// Checks an (edited) map against the skeleton: indices in range, chains
// connected parent to child, limbs below the right anchors. Throws mp::Error
// listing every problem by joint name.
void validate_humanoid(const Skeleton& skeleton, const HumanoidMap& map);

}  // namespace mp
