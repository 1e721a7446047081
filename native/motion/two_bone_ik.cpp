#include "motion/two_bone_ik.h"

namespace mp {

void two_bone_ik(const Vec3& root, const Vec3& mid, const Vec3& end, const Vec3& goal, const Vec3& fallback_axis,
                 Quat* d_upper, Quat* d_lower, bool given_axis) {
  two_bone_ik_t<double>(root, mid, end, goal, fallback_axis, d_upper, d_lower, given_axis);
}

}  // namespace mp
