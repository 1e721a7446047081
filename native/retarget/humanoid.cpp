#include "retarget/humanoid.h"

#include <algorithm>
#include <cctype>
#include <map>
#include <set>

#include "common/error.h"

namespace mp {

namespace {

const char* const kRoleNames[kLimbRoleCount] = {"clavicle", "upper_arm", "forearm", "hand",
                                                "thigh",    "shin",      "foot",    "toe"};

// Base names (after split_joint_name) of sided joints, per role. "shoulder" is
// ambiguous (MotionBuilder/Bandai/Rigify clavicle, 3ds Max upper arm) and is
// resolved from the hierarchy in find_limb.
const std::map<std::string, int>& sided_bases() {
  static const std::map<std::string, int> table = {
      {"collar", Clavicle},   {"clavicle", Clavicle},  {"arm", UpperArm},      {"upperarm", UpperArm},
      {"uparm", UpperArm},    {"shldr", UpperArm},     {"humerus", UpperArm},  {"forearm", Forearm},
      {"lowerarm", Forearm},  {"loarm", Forearm},      {"elbow", Forearm},     {"hand", Hand},
      {"wrist", Hand},        {"upleg", Thigh},        {"upperleg", Thigh},    {"thigh", Thigh},
      {"hip", Thigh},         {"femur", Thigh},        {"leg", Shin},          {"lowerleg", Shin},
      {"loleg", Shin},        {"shin", Shin},          {"calf", Shin},         {"knee", Shin},
      {"foot", Foot},         {"ankle", Foot},         {"toe", Toe},           {"toes", Toe},
      {"toebase", Toe},       {"ball", Toe},
  };
  return table;
}

bool starts_with_ci(const std::string& s, const std::string& prefix) {
  if (s.size() < prefix.size()) return false;
  for (size_t i = 0; i < prefix.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(s[i])) != prefix[i]) return false;
  }
  return true;
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Tokens of a name: split at non-alphanumerics, lower->upper case changes,
// the last capital of a capital run followed by a lower-case letter (LHip ->
// L, Hip) and letter/digit changes.
std::vector<std::string> tokens_of(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  auto flush = [&] {
    if (!cur.empty()) out.push_back(cur);
    cur.clear();
  };
  for (size_t i = 0; i < s.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (!std::isalnum(c)) {
      flush();
      continue;
    }
    if (!cur.empty()) {
      const unsigned char p = static_cast<unsigned char>(cur.back());
      const bool next_lower = i + 1 < s.size() && std::islower(static_cast<unsigned char>(s[i + 1]));
      if ((std::islower(p) && std::isupper(c)) || (std::isupper(p) && std::isupper(c) && next_lower) ||
          (std::isdigit(p) != 0) != (std::isdigit(c) != 0)) {
        flush();
      }
    }
    cur.push_back(static_cast<char>(c));
  }
  flush();
  return out;
}

bool is_ancestor(const Skeleton& s, int a, int j) {
  for (int k = j; k >= 0; k = s.joints[k].parent) {
    if (k == a) return true;
  }
  return false;
}

int depth(const Skeleton& s, int j) {
  int d = 0;
  for (int k = s.joints[j].parent; k >= 0; k = s.joints[k].parent) ++d;
  return d;
}

int common_ancestor(const Skeleton& s, int a, int b) {
  if (a < 0) return b;
  if (b < 0) return a;
  for (int k = a; k >= 0; k = s.joints[k].parent) {
    if (is_ancestor(s, k, b)) return k;
  }
  return -1;
}

// Joints strictly between `from` (exclusive) and `to` (exclusive), parents first.
std::vector<int> path_between(const Skeleton& s, int from, int to) {
  std::vector<int> out;
  for (int k = s.joints[to].parent; k >= 0 && k != from; k = s.joints[k].parent) out.push_back(k);
  std::reverse(out.begin(), out.end());
  return out;
}

std::string name_of(const Skeleton& s, int j) { return j >= 0 ? "'" + s.joints[j].name + "'" : "(none)"; }

}  // namespace

const char* limb_role_name(int role) { return kRoleNames[role]; }
const char* side_name(int side) { return side == Left ? "left" : "right"; }

std::vector<int> HumanoidMap::mapped_joints() const {
  std::vector<int> out;
  for (int j : {pelvis, chest, head}) {
    if (j >= 0) out.push_back(j);
  }
  out.insert(out.end(), spine.begin(), spine.end());
  out.insert(out.end(), neck.begin(), neck.end());
  for (const auto& side : limb) {
    for (int j : side) {
      if (j >= 0) out.push_back(j);
    }
  }
  return out;
}

NameParts split_joint_name(const std::string& full) {
  std::string name = full;
  for (char sep : {':', '|'}) {
    const size_t k = name.rfind(sep);
    if (k != std::string::npos) name = name.substr(k + 1);
  }
  for (const char* prefix : {"cc_base_", "joint_", "bip01_", "bip01 ", "bip001 ", "bip001_", "def-", "org-",
                             "mixamorig_", "mixamorig"}) {
    if (starts_with_ci(name, prefix) && name.size() > std::string(prefix).size()) {
      name = name.substr(std::string(prefix).size());
      break;
    }
  }
  NameParts parts;
  for (const std::string& raw : tokens_of(name)) {
    const std::string t = lower(raw);
    if (std::isdigit(static_cast<unsigned char>(t[0]))) continue;
    int side = -1;
    if (t == "left" || t == "l") side = Left;
    if (t == "right" || t == "r") side = Right;
    if (side >= 0) {
      if (parts.side < 0) parts.side = side;
      continue;
    }
    parts.base += t;
  }
  return parts;
}

namespace {

// Limb roles of one side: candidates by name, each role below the previous
// one found in its chain; the shallowest candidate wins.
void find_limb(const Skeleton& s, const std::vector<NameParts>& parts, int side, HumanoidMap& map) {
  const auto& table = sided_bases();
  std::vector<std::vector<int>> cand(kLimbRoleCount);
  std::vector<int> shoulders;
  for (int j = 0; j < s.size(); ++j) {
    if (parts[j].side != side) continue;
    if (parts[j].base == "shoulder") {
      shoulders.push_back(j);
      continue;
    }
    auto it = table.find(parts[j].base);
    if (it != table.end()) cand[it->second].push_back(j);
  }
  for (int sh : shoulders) {
    // A "shoulder" below a collar/clavicle is the upper arm (3ds Max Biped);
    // otherwise it is the clavicle (MotionBuilder, Bandai, Rigify).
    bool below_clavicle = false;
    for (int c : cand[Clavicle]) below_clavicle |= is_ancestor(s, c, sh) && c != sh;
    cand[below_clavicle ? UpperArm : Clavicle].push_back(sh);
  }
  auto pick = [&](int role, int above) {
    std::vector<int> ok;
    for (int j : cand[role]) {
      if (above < 0 || (is_ancestor(s, above, j) && j != above)) ok.push_back(j);
    }
    if (ok.empty()) {
      if (!cand[role].empty()) {
        map.doubtful.push_back(std::string(side_name(side)) + " " + kRoleNames[role] + ": " +
                               name_of(s, cand[role][0]) + " is not below " + name_of(s, above) + "; left unmapped");
      }
      return -1;
    }
    std::stable_sort(ok.begin(), ok.end(), [&](int a, int b) { return depth(s, a) < depth(s, b); });
    if (ok.size() > 1) {
      std::string others;
      for (size_t k = 1; k < ok.size(); ++k) others += (k > 1 ? ", " : "") + name_of(s, ok[k]);
      map.doubtful.push_back(std::string(side_name(side)) + " " + kRoleNames[role] + ": took " + name_of(s, ok[0]) +
                             ", also matched " + others);
    }
    return ok[0];
  };
  auto& L = map.limb[side];
  int above = -1;
  for (int role : {Clavicle, UpperArm, Forearm, Hand}) {
    L[role] = pick(role, above);
    if (L[role] >= 0) above = L[role];
  }
  above = -1;
  for (int role : {Thigh, Shin, Foot, Toe}) {
    L[role] = pick(role, above);
    if (L[role] >= 0) above = L[role];
  }
}

// The chest is where the arms branch off the spine (-1 without arms).
int find_chest(const Skeleton& s, const HumanoidMap& map) {
  const auto& L = map.limb[Left];
  const auto& R = map.limb[Right];
  for (int role : {UpperArm, Clavicle, Forearm, Hand})
    if (L[role] >= 0 && R[role] >= 0) return common_ancestor(s, L[role], R[role]);
  return -1;
}

// Head: the shallowest joint named "head" below the chest (or anywhere);
// otherwise the end of the spine/neck-named chain above the chest (Rigify
// metarig names its head spine.006). -1 when there is none.
int find_head(const Skeleton& s, const std::vector<NameParts>& parts, int chest) {
  int head = -1;
  for (int j = 0; j < s.size(); ++j) {
    if (parts[j].side < 0 && parts[j].base == "head" && (chest < 0 || is_ancestor(s, chest, j))) {
      if (head < 0 || depth(s, j) < depth(s, head)) head = j;
    }
  }
  if (head >= 0 || chest < 0) return head;
  const auto kids = s.children();
  int k = chest;
  for (bool moved = true; moved;) {
    moved = false;
    for (int c : kids[k]) {
      const std::string& b = parts[c].base;
      if (parts[c].side < 0 && (b == "spine" || b == "neck" || b == "head" || b == "chest")) {
        k = c;
        moved = true;
        break;
      }
    }
  }
  return k != chest ? k : -1;
}

// Throws naming what is missing (legs, head) and every joint of the skeleton.
void require_legs_and_head(const Skeleton& s, const HumanoidMap& map, int head) {
  std::vector<std::string> missing;
  for (int side : {Left, Right}) {
    for (int role : {Thigh, Shin, Foot}) {
      if (map.limb[side][role] < 0) missing.push_back(std::string(side_name(side)) + " " + kRoleNames[role]);
    }
  }
  if (head < 0) missing.push_back("head");
  if (missing.empty()) return;
  std::string names;
  for (int j = 0; j < s.size(); ++j) names += (j ? ", " : "") + s.joints[j].name;
  std::string what;
  for (size_t k = 0; k < missing.size(); ++k) what += (k ? ", " : "") + missing[k];
  fail("skeleton is not humanoid: found no " + what + " among its joints (" + names +
       "); name them in a mapping file");
}

// Pelvis, chest, spine and neck from the legs, the chest found and the head.
void set_axial(const Skeleton& s, int chest, int head, HumanoidMap& map) {
  if (chest < 0) {
    chest = s.joints[head].parent;
    map.doubtful.push_back("no arms found; chest taken as the head's parent " + name_of(s, chest));
  }
  if (!is_ancestor(s, chest, head)) {
    map.doubtful.push_back("head " + name_of(s, head) + " is not below the chest " + name_of(s, chest) +
                           "; chest taken as the head's parent");
    chest = s.joints[head].parent;
  }
  const int pelvis = common_ancestor(s, common_ancestor(s, map.limb[Left][Thigh], map.limb[Right][Thigh]), chest);
  if (pelvis == chest) {
    // Legs hang off the chest joint itself (a very short spine): the chest
    // is the pelvis and the spine is empty.
    chest = -1;
  }
  map.pelvis = pelvis;
  map.head = head;
  if (chest >= 0) {
    map.chest = chest;
    map.spine = path_between(s, pelvis, chest);
    map.neck = path_between(s, chest, head);
  } else {
    map.neck = path_between(s, pelvis, head);
  }
}

}  // namespace

HumanoidMap find_humanoid(const Skeleton& s) {
  s.validate();
  std::vector<NameParts> parts;
  parts.reserve(s.joints.size());
  for (const Joint& j : s.joints) parts.push_back(split_joint_name(j.name));
  HumanoidMap map;
  find_limb(s, parts, Left, map);
  find_limb(s, parts, Right, map);
  const int chest = find_chest(s, map);
  const int head = find_head(s, parts, chest);
  require_legs_and_head(s, map, head);
  set_axial(s, chest, head, map);
  validate_humanoid(s, map);
  return map;
}

void validate_humanoid(const Skeleton& s, const HumanoidMap& m) {
  std::vector<std::string> problems;
  auto in_range = [&](int j) { return j >= -1 && j < s.size(); };
  auto below = [&](int a, int j) { return a >= 0 && j >= 0 && a != j && is_ancestor(s, a, j); };
  bool ranges = in_range(m.pelvis) && in_range(m.chest) && in_range(m.head);
  for (int j : m.spine) ranges &= in_range(j) && j >= 0;
  for (int j : m.neck) ranges &= in_range(j) && j >= 0;
  for (const auto& side : m.limb) {
    for (int j : side) ranges &= in_range(j);
  }
  require(ranges, "humanoid map names joints outside the skeleton");
  if (m.pelvis < 0) problems.push_back("no pelvis");
  if (m.head < 0) problems.push_back("no head");
  std::set<int> seen;
  for (int j : m.mapped_joints()) {
    if (!seen.insert(j).second) problems.push_back("joint " + name_of(s, j) + " has two roles");
  }
  // Axial chain: pelvis -> spine... -> chest -> neck... -> head, parent to child.
  std::vector<int> axial{m.pelvis};
  axial.insert(axial.end(), m.spine.begin(), m.spine.end());
  if (m.chest >= 0) axial.push_back(m.chest);
  axial.insert(axial.end(), m.neck.begin(), m.neck.end());
  axial.push_back(m.head);
  if (m.pelvis >= 0 && m.head >= 0) {
    for (size_t k = 1; k < axial.size(); ++k) {
      if (s.joints[axial[k]].parent != axial[k - 1]) {
        problems.push_back("spine chain broken: parent of " + name_of(s, axial[k]) + " is " +
                           name_of(s, s.joints[axial[k]].parent) + ", not " + name_of(s, axial[k - 1]));
      }
    }
  }
  const int arm_anchor = m.chest >= 0 ? m.chest : m.pelvis;
  for (int side : {Left, Right}) {
    const auto& L = m.limb[side];
    for (int role : {Thigh, Shin, Foot}) {
      if (L[role] < 0) problems.push_back(std::string("no ") + side_name(side) + " " + kRoleNames[role]);
    }
    auto chain = [&](std::initializer_list<int> roles, int anchor) {
      int above = anchor;
      for (int role : roles) {
        const int j = L[role];
        if (j < 0) continue;
        if (above >= 0 && !below(above, j)) {
          problems.push_back(std::string(side_name(side)) + " " + kRoleNames[role] + " " + name_of(s, j) +
                             " is not below " + name_of(s, above));
        }
        above = j;
      }
    };
    chain({Thigh, Shin, Foot, Toe}, m.pelvis);
    chain({Clavicle, UpperArm, Forearm, Hand}, arm_anchor);
  }
  if (!problems.empty()) {
    std::string msg = "invalid humanoid mapping:";
    for (const auto& p : problems) msg += "\n  " + p;
    fail(msg);
  }
}

}  // namespace mp
