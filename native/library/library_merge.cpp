#include "library/library_merge.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>

#include "common/error.h"
#include "library/library_file.h"
#include "library/rotation_terms.h"
#include "motion/database.h"

namespace mp {

namespace {

using rotation_terms::Mat3;
using rotation_terms::quat_matrix;
using rotation_terms::times;

// Joints from joint 0's child down to the pelvis (empty when the pelvis is the root).
std::vector<int> rest_chain(const Skeleton& s) {
  int j = s.pelvis();
  if (j <= 0) return {};
  std::vector<int> chain{j};
  while (s.joints[static_cast<size_t>(chain.front())].parent > 0)
    chain.insert(chain.begin(), s.joints[static_cast<size_t>(chain.front())].parent);
  return chain;
}

// Python's json.dumps of a string (ASCII only: other code points as \uXXXX,
// surrogate pairs above U+FFFF), so build_info reads as it always has. A byte
// that does not start a whole UTF-8 sequence is written as its own code.
std::string json_string(const std::string& s) {
  std::string out = "\"";
  char buf[16];
  auto code = [&](unsigned v) {
    std::snprintf(buf, sizeof buf, "\\u%04x", v);
    out += buf;
  };
  for (size_t i = 0; i < s.size();) {
    const unsigned c = static_cast<unsigned char>(s[i]);
    const size_t extra = c >= 0xF0 ? 3 : c >= 0xE0 ? 2 : c >= 0xC0 ? 1 : 0;
    bool whole = extra > 0 && i + extra < s.size();
    for (size_t k = 1; whole && k <= extra; ++k) whole = (static_cast<unsigned char>(s[i + k]) & 0xC0u) == 0x80u;
    if (whole) {
      unsigned v = c & (0x3Fu >> extra);
      for (size_t k = 1; k <= extra; ++k) v = (v << 6) | (static_cast<unsigned char>(s[i + k]) & 0x3Fu);
      i += extra + 1;
      if (v >= 0x10000) {
        code(0xD800 + ((v - 0x10000) >> 10));
        code(0xDC00 + ((v - 0x10000) & 0x3FF));
      } else {
        code(v);
      }
      continue;
    }
    ++i;
    if (c == '"') out += "\\\"";
    else if (c == '\\') out += "\\\\";
    else if (c == '\n') out += "\\n";
    else if (c == '\r') out += "\\r";
    else if (c == '\t') out += "\\t";
    else if (c == '\b') out += "\\b";
    else if (c == '\f') out += "\\f";
    else if (c < 0x20 || c >= 0x80) code(c);
    else out += static_cast<char>(c);
  }
  return out + "\"";
}

void shift_frames(Patch& p, std::int32_t shift) {
  for (RootSample& s : p.samples) s.frame += shift;
  for (Portal& q : p.entries) q.pose_frame += shift;
  for (Portal& q : p.exits) q.pose_frame += shift;
  for (SampleRun& r : p.recipe_runs) r.first_frame += shift;
}

// The merged ground path (Patch::recipes place it): both libraries' paths,
// zeros for a library without one (its patches have no recipes); empty when
// neither has one. Recipes that no longer remake their samples only cost
// file size (the writer checks).
std::vector<double> merged_ground(const LibraryMotion& a, const LibraryMotion& b) {
  const size_t na = 3 * static_cast<size_t>(a.frame_count()), nb = 3 * static_cast<size_t>(b.frame_count());
  if (a.ground.size() != na && b.ground.size() != nb) return {};
  std::vector<double> out = a.ground.size() == na ? a.ground : std::vector<double>(na, 0.0);
  if (b.ground.size() == nb) out.insert(out.end(), b.ground.begin(), b.ground.end());
  else out.resize(na + nb, 0.0);
  return out;
}

// Existing patches with a same-named added one in their place (the last added
// of that name, into the first existing of it), then the added patches whose
// name no existing patch has.
std::vector<Patch> merged_patches(const std::vector<Patch>& existing, const std::vector<Patch>& added) {
  std::map<std::string, size_t> by_name;
  for (size_t i = 0; i < added.size(); ++i) by_name[added[i].name] = i;
  std::vector<Patch> out;
  for (const Patch& p : existing) {
    auto it = by_name.find(p.name);
    if (it == by_name.end()) {
      out.push_back(p);
    } else {
      out.push_back(added[it->second]);
      by_name.erase(it);
    }
  }
  for (const Patch& p : added)
    if (by_name.count(p.name)) out.push_back(p);
  return out;
}

// Drops the frames no patch plays (after a replacement) and re-indexes.
void drop_unused_frames(Library& lib) {
  const int frames = lib.motion.frame_count();
  std::vector<char> used(static_cast<size_t>(frames), 0);
  auto mark = [&](std::int32_t f) {
    require(f >= 0 && f < frames, "merged library: a patch plays frame " + std::to_string(f) + " of " +
                                      std::to_string(frames));
    used[static_cast<size_t>(f)] = 1;
  };
  for (const Patch& p : lib.patches) {
    for (const RootSample& s : p.samples) mark(s.frame);
    for (const Portal& q : p.entries) mark(q.pose_frame);
    for (const Portal& q : p.exits) mark(q.pose_frame);
  }
  std::vector<std::int32_t> old_to_new(static_cast<size_t>(frames), -1);
  std::int32_t kept = 0;
  for (int f = 0; f < frames; ++f)
    if (used[static_cast<size_t>(f)]) old_to_new[static_cast<size_t>(f)] = kept++;
  if (kept == frames) return;
  for (Patch& p : lib.patches) {
    for (RootSample& s : p.samples) s.frame = old_to_new[static_cast<size_t>(s.frame)];
    for (Portal& q : p.entries) q.pose_frame = old_to_new[static_cast<size_t>(q.pose_frame)];
    for (Portal& q : p.exits) q.pose_frame = old_to_new[static_cast<size_t>(q.pose_frame)];
    for (SampleRun& r : p.recipe_runs)  // a run's frames are played, so kept and still consecutive
      if (r.frame_count > 0 && r.first_frame >= 0 && r.first_frame < frames)
        r.first_frame = old_to_new[static_cast<size_t>(r.first_frame)];
  }
  const size_t J = static_cast<size_t>(lib.motion.skeleton.size());
  LibraryMotion& m = lib.motion;
  for (int f = 0; f < frames; ++f) {
    const std::int32_t to = old_to_new[static_cast<size_t>(f)];
    if (to < 0) continue;
    std::copy_n(m.rotations.begin() + static_cast<std::ptrdiff_t>(f * J * 4), J * 4,
                m.rotations.begin() + static_cast<std::ptrdiff_t>(static_cast<size_t>(to) * J * 4));
    std::copy_n(m.root_offsets.begin() + f * 3, 3, m.root_offsets.begin() + to * 3);
    if (m.ground.size() == 3 * static_cast<size_t>(frames))
      std::copy_n(m.ground.begin() + f * 3, 3, m.ground.begin() + to * 3);
  }
  if (m.ground.size() == 3 * static_cast<size_t>(frames)) m.ground.resize(static_cast<size_t>(kept) * 3);
  m.rotations.resize(static_cast<size_t>(kept) * J * 4);
  m.root_offsets.resize(static_cast<size_t>(kept) * 3);
}

void require_same_character(const LibraryMotion& a, const LibraryMotion& b) {
  if (a.skeleton.names() != b.skeleton.names() || a.skeleton.parents() != b.skeleton.parents())
    throw Error("the library plays another skeleton than these prop takes: retarget the prop takes onto the "
                "library's character first (library " + std::to_string(a.skeleton.size()) + " joints, takes " +
                std::to_string(b.skeleton.size()) + " joints)");
  // 30 vs 30.00003 (a 0.033333 s frame time) is the same rate (same_frame_rate).
  if (!same_frame_rate(a.fps, b.fps)) {
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  "frame rates differ: library %.9g fps, added patches %.9g fps (more than 1e-4 apart); build the "
                  "added takes at the library's rate (--fps %.9g, or leave --fps out when adding to the library)",
                  a.fps, b.fps, a.fps);
    throw Error(buf);
  }
}

}  // namespace

std::vector<float> refold_root_offsets(const LibraryMotion& motion, const std::vector<Vec3>& offsets) {
  const Skeleton& s = motion.skeleton;
  require(offsets.size() == static_cast<size_t>(s.size()), "refold: one rest offset per joint needed");
  const std::vector<int> chain = rest_chain(s);
  bool same = true;
  for (int j : chain) same = same && s.joints[static_cast<size_t>(j)].offset == offsets[static_cast<size_t>(j)];
  if (same) return motion.root_offsets;
  const size_t J = static_cast<size_t>(s.size());
  std::vector<float> out(motion.root_offsets.size());
  for (int f = 0; f < motion.frame_count(); ++f) {
    const float* q = motion.rotations.data() + static_cast<size_t>(f) * J * 4;
    double root[3] = {motion.root_offsets[f * 3 + 0], motion.root_offsets[f * 3 + 1], motion.root_offsets[f * 3 + 2]};
    Mat3 c = quat_matrix(q);
    for (int j : chain) {  // joint 0 + rest chain = pelvis: swap the chain's rest offsets
      const Vec3 d = s.joints[static_cast<size_t>(j)].offset - offsets[static_cast<size_t>(j)];
      for (int r = 0; r < 3; ++r) {
        double v = 0.0;
        for (int k = 0; k < 3; ++k) v += c[r][k] * d[k];
        root[r] = root[r] + v;
      }
      c = times(c, quat_matrix(q + static_cast<size_t>(j) * 4));
    }
    for (int r = 0; r < 3; ++r) out[static_cast<size_t>(f) * 3 + static_cast<size_t>(r)] = static_cast<float>(root[r]);
  }
  return out;
}

Library merge_libraries(const Library* existing, const Library& added) {
  if (existing == nullptr || existing->patches.empty()) return added;
  const LibraryMotion& a = existing->motion;
  const LibraryMotion& b = added.motion;
  require_same_character(a, b);
  require(static_cast<std::int64_t>(a.frame_count()) + b.frame_count() <= INT32_MAX,
          "merged library: more than 2^31 frames");
  Library out;
  out.motion = a;  // skeleton (End Sites, channels), fps, frames
  std::vector<Patch> shifted = added.patches;
  for (Patch& p : shifted) shift_frames(p, a.frame_count());
  out.patches = merged_patches(existing->patches, shifted);
  std::vector<Vec3> rest;
  for (const Joint& j : a.skeleton.joints) rest.push_back(j.offset);
  const std::vector<float> root = refold_root_offsets(b, rest);
  out.motion.rotations.insert(out.motion.rotations.end(), b.rotations.begin(), b.rotations.end());
  out.motion.root_offsets.insert(out.motion.root_offsets.end(), root.begin(), root.end());
  out.motion.sources.insert(out.motion.sources.end(), b.sources.begin(), b.sources.end());
  out.motion.ground = merged_ground(a, b);
  if (out.patches.size() < existing->patches.size() + added.patches.size()) drop_unused_frames(out);
  out.build_info = "{\"library\": " + json_string(existing->build_info) + ", \"added\": " +
                   json_string(added.build_info) + "}";
  validate_library(out, "merged library");
  return out;
}

}  // namespace mp
