// Default joint weights of the frame distance (frame_distance.h).
#include "motion/frame_distance.h"

#include "common/error.h"

namespace mp {

std::vector<double> default_joint_weights(const Skeleton& skeleton, const std::vector<std::string>& ignored_joints) {
  const int n = skeleton.size();
  const int pelvis = skeleton.pelvis();
  const auto children = skeleton.children();
  std::vector<int> depth(n, -1);  // below the pelvis; -1 = not in the pelvis subtree
  std::vector<bool> ignored(n, false);
  for (const std::string& name : ignored_joints) {
    const int j = skeleton.find(name);
    require(j >= 0, "similarity: ignored joint '" + name + "' is not in the skeleton");
    ignored[j] = true;
  }
  depth[pelvis] = 0;
  for (int j = pelvis + 1; j < n; ++j) {  // parents come first
    const int p = skeleton.joints[j].parent;
    if (depth[p] >= 0) depth[j] = depth[p] + 1;
    if (ignored[p]) ignored[j] = true;
  }
  std::vector<double> w(n, 0.0);
  double sum = 0;
  for (int j = 0; j < n; ++j) {
    if (depth[j] < 0 || ignored[j]) continue;
    if (children[j].empty() && j != pelvis) continue;  // end effectors
    w[j] = 1.0 / (1.0 + depth[j]);
    sum += w[j];
  }
  for (double& x : w) x /= sum;
  return w;
}

}  // namespace mp
