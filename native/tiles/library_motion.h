#pragma once
// The canonical motion a library plays (patch.h, LibraryMotion): selected
// source frames re-expressed relative to the pelvis ground frame, with the
// per-frame translations of the joints between the root and the pelvis
// folded into the root offset and every other joint on its rest offset.
#include <vector>

#include "library/patch.h"
#include "motion/database.h"
#include "tiles/ground_path.h"

namespace mp {

// LibraryMotion of source frames `frames` (any order; library frame i is
// source frame frames[i]). `db` in metres, `path` = ground_path(db).
LibraryMotion make_library_motion(const Database& db, const GroundPath& path, const std::vector<int>& frames);

// Largest world-space joint position error [m] that folding per-frame
// translations into the root introduces, over every frame and every joint
// from the pelvis down (the chain above the pelvis only carries it).
// 0 when non-root position channels repeat OFFSET (Bandai Namco).
double fold_error(const Database& db);

}  // namespace mp
