#pragma once
// Adding one library's patches to another (a prop patch built from its own
// takes joins the tile library it will be placed in): one skeleton, one
// frame rate, the added frames appended and re-indexed.
#include "library/patch.h"

namespace mp {

// `added`'s patches put into `existing`. A patch with the name of an
// existing one replaces it in its place (a rebuilt prop keeps its index) and
// the frames only the replaced patch played are dropped; the remaining frames
// keep their order, so patches whose frames all come before the dropped ones
// keep their frame indices. New patches follow the existing ones. The merged
// library plays `existing`'s skeleton (End Sites, channels and rest offsets):
// the added root offsets are refolded onto it (refold_root_offsets).
// build_info becomes {"library": existing's, "added": added's} (JSON).
// Throws mp::Error, changing nothing, when the two play other skeletons
// (joint names or parents) or other frame rates. `existing` null or without
// patches: `added` itself.
Library merge_libraries(const Library* existing, const Library& added);

// `motion`'s root offsets (frames x 3, float) for the rest `offsets` of a
// skeleton with the same joints: every joint from the pelvis down keeps its
// world pose. A floor-reference build chooses the pelvis rest offset from its
// own frames (the standing rest chain), so two builds of one character differ
// on the chain from joint 0 to the pelvis; the difference is carried into
// joint 0's offset through the chain's per-frame rotations.
std::vector<float> refold_root_offsets(const LibraryMotion& motion, const std::vector<Vec3>& offsets);

}  // namespace mp
