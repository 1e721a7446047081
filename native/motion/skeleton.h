#pragma once
// A joint hierarchy as read from a BVH HIERARCHY section (or built by the
// retargeter). Joints are stored parents-first, so a single forward pass over
// the array is a valid traversal order for forward kinematics.
#include <cstdint>
#include <string>
#include <vector>

#include "motion/quat.h"

namespace mp {

enum class Channel : std::uint8_t { Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation };

inline bool is_position(Channel c) { return c <= Channel::Zposition; }
// Axis index 0/1/2 of a channel (X/Y/Z), whether position or rotation.
inline int channel_axis(Channel c) { return static_cast<int>(c) % 3; }
const char* channel_name(Channel c);

struct Joint {
  std::string name;
  int parent = -1;                       // -1 only for joint 0 (the root)
  Vec3 offset = Vec3::Zero();            // rest offset in the parent's frame [file units x scale]
  std::vector<Channel> channels;         // in file order
  bool has_end_site = false;
  Vec3 end_site = Vec3::Zero();          // End Site offset in this joint's frame

  bool has_position_channels() const;
  // Rotation channel axes in file order (outermost first); 0 if none.
  int rotation_order(int axes[3]) const;
};

class Skeleton {
 public:
  std::vector<Joint> joints;

  int size() const { return static_cast<int>(joints.size()); }
  // Index of the joint called `name`, or -1.
  int find(const std::string& name) const;
  std::vector<std::string> names() const;
  std::vector<int> parents() const;
  std::vector<std::vector<int>> children() const;
  int channel_count() const;

  // Throws mp::Error when the structure is invalid (empty, parents not before
  // children, duplicate names, more than one root).
  void validate() const;

  // Same joint names, parents and channel layouts (offsets may differ).
  bool same_topology(const Skeleton& other) const;

  // The pelvis: the first joint (in order) where two or more limbs branch,
  // a limb being a child whose subtree is at least 3 joints deep (legs and
  // spine branch there; twist and share bones, fingers do not count).
  // Falls back to joint 0. Some exporters put a static "root" above the
  // pelvis (Bandai Namco joint_Root, iClone RL_BoneRoot); the locomotion
  // trajectory lives on the pelvis. Gives Hips (Bandai, CMU, PyMO, SFU), hip
  // (Daz) and CC_Base_Hip (iClone: CC_Base_Hip -> Pelvis + Waist).
  int pelvis() const;

  // Largest distance between rest joint positions along the vertical axis
  // `up_axis` of the file (used as "the skeleton's height" for tolerances).
  double rest_height(int up_axis = 1) const;

  void scale(double factor);
};

// The one Skeleton from plain arrays (the bindings' make_skeleton, a library
// made from arrays): joints parents first; `offsets` joints x 3 row-major;
// `end_sites` joints x 3 with NaN rows where a joint has none, or null for
// none at all; channels as axis/kind pairs ("XpYpZpZrXrYr": X position ...
// Y rotation) for joint 0 and for every other joint. Validated (mp::Error).
Skeleton skeleton_from_arrays(const std::vector<std::string>& names, const std::vector<int>& parents,
                              const double* offsets, const double* end_sites,
                              const std::string& root_channels = "XpYpZpZrXrYr",
                              const std::string& joint_channels = "ZrXrYr");

}  // namespace mp
