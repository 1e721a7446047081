#include "tiles/library_motion.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"
#include "library/floor_root.h"

namespace mp {

namespace {

std::vector<int> chain_to(const Skeleton& s, int joint) {
  std::vector<int> chain;
  for (int j = joint; j >= 0; j = s.joints[j].parent) chain.insert(chain.begin(), j);
  return chain;
}

// Pelvis world position of source frame f (per-frame translations).
Vec3 pelvis_position(const Database& db, int f, const std::vector<int>& chain, const Quat& base) {
  Quat r = base;
  Vec3 p = Vec3::Zero();
  for (int j : chain) {
    p += r * load_vec3(db.translation(f, j));
    r = r * load_quat(db.rotation(f, j));
  }
  return p;
}

// World root position after folding: the pelvis stays where it is, the chain
// joints between root and pelvis take their rest offsets in `skeleton`.
Vec3 folded_root_position(const Database& db, const Skeleton& skeleton, int f, const std::vector<int>& chain,
                          const Quat& base) {
  Quat r = base * load_quat(db.rotation(f, chain.front()));
  Vec3 d = Vec3::Zero();
  for (size_t i = 1; i < chain.size(); ++i) {
    d += r * skeleton.joints[chain[i]].offset;
    r = r * load_quat(db.rotation(f, chain[i]));
  }
  return pelvis_position(db, f, chain, base) - d;  // pelvis world position minus the rest chain
}

// Joint 0's rotation and translation of every library frame, relative to the
// pelvis ground frame, with the chain on `m.skeleton`'s rest offsets.
void fill_root(const Database& db, const GroundPath& path, const std::vector<int>& frames,
               const std::vector<int>& chain, LibraryMotion& m) {
  const int joints = db.joint_count();
  const Quat base = y_up_to_z_up();
  for (size_t i = 0; i < frames.size(); ++i) {
    const int f = frames[i];
    const Quat to_ground = axis_rotation(2, -path.yaw[f]);
    const Vec3 origin(path.x[f], path.y[f], 0.0);
    const Quat r0 = (to_ground * base * load_quat(db.rotation(f, 0))).normalized();
    const Vec3 p0 = to_ground * (folded_root_position(db, m.skeleton, f, chain, base) - origin);
    float* rot = &m.rotations[i * joints * 4];
    rot[0] = static_cast<float>(r0.w());
    rot[1] = static_cast<float>(r0.x());
    rot[2] = static_cast<float>(r0.y());
    rot[3] = static_cast<float>(r0.z());
    for (int k = 0; k < 3; ++k) m.root_offsets[i * 3 + k] = static_cast<float>(p0[k]);
  }
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// A floor-reference root (library/floor_root.h) stands under the pelvis at
// play time, the rest chain from joint 0 to the pelvis kept vertical. Some
// exporters (Bandai Namco) write the pelvis OFFSET as the first frame's
// capture position, metres off to the side, which would put joint 0 that far
// below the floor. The standing offset: the rest chain straight up (joint 0's
// mean up axis) by the median pelvis height above the floor, so joint 0 plays
// on the floor the feet stand on (Bandai's own joint_Root is 4 cm below it).
// Returns false for other skeletons.
bool standing_pelvis_offset(const Database& db, const std::vector<int>& frames, const std::vector<int>& chain,
                            const LibraryMotion& m, Vec3& offset) {
  std::vector<rt::V3> rest;
  for (const Joint& j : m.skeleton.joints)
    rest.push_back({static_cast<float>(j.offset.x()), static_cast<float>(j.offset.y()), static_cast<float>(j.offset.z())});
  if (frames.empty() || !detect_floor_root(m, rest).active) return false;
  const Quat base = y_up_to_z_up();
  std::vector<double> height;
  Vec3 up = Vec3::Zero();
  for (int f : frames) {
    const Quat r0 = base * load_quat(db.rotation(f, 0));
    height.push_back(pelvis_position(db, f, chain, base).z());
    up += r0.conjugate() * Vec3::UnitZ();
  }
  if (up.norm() < 1e-9) return false;
  offset = median(height) * up.normalized();
  for (size_t i = 1; i + 1 < chain.size(); ++i) offset -= m.skeleton.joints[chain[i]].offset;
  return true;
}

}  // namespace

LibraryMotion make_library_motion(const Database& db, const GroundPath& path, const std::vector<int>& frames) {
  const int joints = db.joint_count();
  require(path.frame_count() == db.frame_count(), "library motion: ground path does not match the database");
  LibraryMotion m;
  m.skeleton = db.skeleton;
  m.fps = db.fps;
  m.rotations.resize(frames.size() * joints * 4);
  m.root_offsets.resize(frames.size() * 3);
  for (const Take& t : db.takes) m.sources.push_back(t.source);
  for (size_t i = 0; i < frames.size(); ++i) {
    const int f = frames[i];
    require(f >= 0 && f < db.frame_count(), "library motion: frame out of range");
    for (int j = 1; j < joints; ++j)
      for (int k = 0; k < 4; ++k) m.rotations[(i * joints + j) * 4 + k] = static_cast<float>(db.rotation(f, j)[k]);
  }
  const std::vector<int> chain = chain_to(db.skeleton, db.skeleton.pelvis());
  fill_root(db, path, frames, chain, m);
  // Every joint from the pelvis down keeps its world pose: joint 0's
  // translation is refolded against the new rest chain.
  Vec3 standing;
  if (standing_pelvis_offset(db, frames, chain, m, standing)) {
    m.skeleton.joints[chain.back()].offset = standing;
    fill_root(db, path, frames, chain, m);
  }
  return m;
}

double fold_error(const Database& db) {
  const int joints = db.joint_count();
  const int pelvis = db.skeleton.pelvis();
  const std::vector<int> chain = chain_to(db.skeleton, pelvis);
  std::vector<char> below(joints, 0);
  for (int j = 0; j < joints; ++j) {
    const int p = db.skeleton.joints[j].parent;
    below[j] = j == pelvis || (p >= 0 && below[p]);
  }
  const Quat base = y_up_to_z_up();
  double worst = 0.0;
  std::vector<Vec3> pa(joints), pb(joints);
  std::vector<Quat> ra(joints);
  for (int f = 0; f < db.frame_count(); ++f) {
    const Vec3 root_b = folded_root_position(db, db.skeleton, f, chain, base);
    for (int j = 0; j < joints; ++j) {
      const int p = db.skeleton.joints[j].parent;
      const Quat local = load_quat(db.rotation(f, j));
      const Vec3 t = load_vec3(db.translation(f, j));
      if (p < 0) {
        pa[j] = base * t;
        pb[j] = root_b;
        ra[j] = base * local;
      } else {
        pa[j] = pa[p] + ra[p] * t;
        pb[j] = pb[p] + ra[p] * db.skeleton.joints[j].offset;
        ra[j] = ra[p] * local;
      }
      if (below[j]) worst = std::max(worst, (pa[j] - pb[j]).norm());
    }
  }
  return worst;
}

}  // namespace mp
