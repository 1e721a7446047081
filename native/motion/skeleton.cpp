#include "motion/skeleton.h"

#include <algorithm>
#include <cmath>
#include <unordered_set>

#include "common/error.h"

namespace mp {

const char* channel_name(Channel c) {
  static const char* names[] = {"Xposition", "Yposition", "Zposition",
                                "Xrotation", "Yrotation", "Zrotation"};
  return names[static_cast<int>(c)];
}

bool Joint::has_position_channels() const {
  return std::any_of(channels.begin(), channels.end(), is_position);
}

int Joint::rotation_order(int axes[3]) const {
  int n = 0;
  for (Channel c : channels) {
    if (!is_position(c) && n < 3) axes[n++] = channel_axis(c);
  }
  return n;
}

int Skeleton::find(const std::string& name) const {
  for (int j = 0; j < size(); ++j) {
    if (joints[j].name == name) return j;
  }
  return -1;
}

std::vector<std::string> Skeleton::names() const {
  std::vector<std::string> out;
  out.reserve(joints.size());
  for (const Joint& j : joints) out.push_back(j.name);
  return out;
}

std::vector<int> Skeleton::parents() const {
  std::vector<int> out;
  out.reserve(joints.size());
  for (const Joint& j : joints) out.push_back(j.parent);
  return out;
}

std::vector<std::vector<int>> Skeleton::children() const {
  std::vector<std::vector<int>> out(joints.size());
  for (int j = 1; j < size(); ++j) out[joints[j].parent].push_back(j);
  return out;
}

int Skeleton::channel_count() const {
  int n = 0;
  for (const Joint& j : joints) n += static_cast<int>(j.channels.size());
  return n;
}

void Skeleton::validate() const {
  require(!joints.empty(), "skeleton has no joints");
  require(joints[0].parent == -1, "joint 0 '" + joints[0].name + "' must be the root");
  std::unordered_set<std::string> seen;
  for (int j = 0; j < size(); ++j) {
    const Joint& joint = joints[j];
    require(!joint.name.empty(), "joint " + std::to_string(j) + " has an empty name");
    require(seen.insert(joint.name).second, "duplicate joint name '" + joint.name + "'");
    if (j > 0) {
      require(joint.parent >= 0 && joint.parent < j,
              "joint '" + joint.name + "' must come after its parent");
    }
    int rot = 0;
    for (Channel c : joint.channels) rot += is_position(c) ? 0 : 1;
    require(rot <= 3, "joint '" + joint.name + "' has more than three rotation channels");
  }
}

bool Skeleton::same_topology(const Skeleton& other) const {
  if (size() != other.size()) return false;
  for (int j = 0; j < size(); ++j) {
    const Joint& a = joints[j];
    const Joint& b = other.joints[j];
    if (a.name != b.name || a.parent != b.parent || a.channels != b.channels) return false;
  }
  return true;
}

int Skeleton::pelvis() const {
  // Subtree depth in joints (1 for a leaf); parents come first, so one
  // backward pass suffices.
  const auto kids = children();
  std::vector<int> depth(joints.size(), 1);
  for (int j = size() - 1; j > 0; --j) depth[joints[j].parent] = std::max(depth[joints[j].parent], depth[j] + 1);
  constexpr int kLimbDepth = 3;  // thigh-calf-foot, or a spine of three joints
  for (int j = 0; j < size(); ++j) {
    int limbs = 0;
    for (int k : kids[j]) limbs += depth[k] >= kLimbDepth ? 1 : 0;
    if (limbs >= 2) return j;
  }
  return 0;
}

double Skeleton::rest_height(int up_axis) const {
  std::vector<Vec3> pos(joints.size());
  double lo = 0.0, hi = 0.0;
  for (int j = 0; j < size(); ++j) {
    pos[j] = joints[j].offset + (j > 0 ? pos[joints[j].parent] : Vec3::Zero());
    Vec3 tip = pos[j] + joints[j].end_site;
    double a = pos[j][up_axis], b = joints[j].has_end_site ? tip[up_axis] : a;
    if (j == 0) lo = hi = a;
    lo = std::min({lo, a, b});
    hi = std::max({hi, a, b});
  }
  return hi - lo;
}

void Skeleton::scale(double factor) {
  for (Joint& j : joints) {
    j.offset *= factor;
    j.end_site *= factor;
  }
}

namespace {

std::vector<Channel> parse_channel_spec(const std::string& spec) {
  require(spec.size() % 2 == 0, "channel spec must be pairs like 'XpYpZpZrXrYr', got '" + spec + "'");
  std::vector<Channel> out;
  for (size_t k = 0; k + 1 < spec.size(); k += 2) {
    const char axis = spec[k], kind = spec[k + 1];
    require((axis == 'X' || axis == 'Y' || axis == 'Z') && (kind == 'p' || kind == 'r'),
            "channel spec must be pairs like 'XpYpZpZrXrYr', got '" + spec + "'");
    out.push_back(static_cast<Channel>((kind == 'r' ? 3 : 0) + (axis - 'X')));
  }
  return out;
}

}  // namespace

Skeleton skeleton_from_arrays(const std::vector<std::string>& names, const std::vector<int>& parents,
                              const double* offsets, const double* end_sites, const std::string& root_channels,
                              const std::string& joint_channels) {
  require(parents.size() == names.size(), "skeleton: joint_names and parents differ in length");
  const std::vector<Channel> root = parse_channel_spec(root_channels), other = parse_channel_spec(joint_channels);
  Skeleton s;
  for (size_t j = 0; j < names.size(); ++j) {
    Joint joint;
    joint.name = names[j];
    joint.parent = parents[j];
    joint.offset = Vec3(offsets[3 * j], offsets[3 * j + 1], offsets[3 * j + 2]);
    joint.has_end_site = end_sites != nullptr && std::isfinite(end_sites[3 * j]);
    if (joint.has_end_site) joint.end_site = Vec3(end_sites[3 * j], end_sites[3 * j + 1], end_sites[3 * j + 2]);
    joint.channels = j == 0 ? root : other;
    s.joints.push_back(joint);
  }
  s.validate();
  return s;
}

}  // namespace mp
