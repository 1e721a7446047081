#pragma once
// Two-bone limb IK (hip-knee-ankle), one implementation for the retargeter's
// foot IK (retarget/retarget.cpp) and the crowd's contact locking
// (runtime/foot_lock.cpp).
#include "motion/quat.h"

namespace mp {

// Two-bone IK: world rotations of the upper (thigh) and lower (shin) bones
// so that the end (ankle) reaches `goal` from `root` (hip), bending in the
// current knee plane (`fallback_axis` when the leg is straight; always about
// `fallback_axis` with given_axis, for legs near straight, whose current
// plane is noise and would turn the knee sideways), so the knee keeps its
// direction. Lengths are kept; the leg never straightens past
// (1 - 1e-6) of its length, and unreachable goals are approached along the
// line. Returns the world pre-rotations applied: upper' = d_upper * upper,
// lower' = d_lower * lower.
void two_bone_ik(const Vec3& root, const Vec3& mid, const Vec3& end, const Vec3& goal, const Vec3& fallback_axis,
                 Quat* d_upper, Quat* d_lower, bool given_axis = false);

}  // namespace mp
