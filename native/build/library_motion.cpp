#include "build/library_motion.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"

namespace mp {

namespace {

std::vector<int> chain_to(const Skeleton& s, int joint) {
  std::vector<int> chain;
  for (int j = joint; j >= 0; j = s.joints[j].parent) chain.insert(chain.begin(), j);
  return chain;
}

// World root position after folding: the pelvis stays where it is, the chain
// joints between root and pelvis take their rest offsets.
Vec3 folded_root_position(const Database& db, int f, const std::vector<int>& chain, const Quat& base) {
  Quat r = base;
  Vec3 p = Vec3::Zero(), d = Vec3::Zero();
  for (size_t i = 0; i < chain.size(); ++i) {
    const int j = chain[i];
    p += r * load_vec3(db.translation(f, j));
    if (i > 0) d += r * db.skeleton.joints[j].offset;
    r = r * load_quat(db.rotation(f, j));
  }
  return p - d;  // pelvis world position minus the rest chain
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
  const std::vector<int> chain = chain_to(db.skeleton, db.skeleton.pelvis());
  const Quat base = y_up_to_z_up();
  for (size_t i = 0; i < frames.size(); ++i) {
    const int f = frames[i];
    require(f >= 0 && f < db.frame_count(), "library motion: frame out of range");
    const Quat to_ground = axis_rotation(2, -path.yaw[f]);
    const Vec3 origin(path.x[f], path.y[f], 0.0);
    const Quat r0 = (to_ground * base * load_quat(db.rotation(f, 0))).normalized();
    const Vec3 p0 = to_ground * (folded_root_position(db, f, chain, base) - origin);
    float* rot = &m.rotations[i * joints * 4];
    rot[0] = static_cast<float>(r0.w());
    rot[1] = static_cast<float>(r0.x());
    rot[2] = static_cast<float>(r0.y());
    rot[3] = static_cast<float>(r0.z());
    for (int j = 1; j < joints; ++j)
      for (int k = 0; k < 4; ++k) rot[j * 4 + k] = static_cast<float>(db.rotation(f, j)[k]);
    for (int k = 0; k < 3; ++k) m.root_offsets[i * 3 + k] = static_cast<float>(p0[k]);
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
    const Vec3 root_b = folded_root_position(db, f, chain, base);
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
