#pragma once
// Loading many BVH takes into one database.
#include <string>
#include <vector>

#include "io/bvh.h"

namespace mp {

struct LoadOptions {
  BvhOptions bvh;
  double target_fps = 0.0;  // > 0: resample every take to this rate before joining [fps]
};

// Read `paths` (in parallel, one file per thread) and join them in the given
// order. All files must share one skeleton topology; frame rates must agree
// unless target_fps is set. Throws mp::Error naming the first bad file.
Database load_bvh_files(const std::vector<std::string>& paths, const LoadOptions& options = {});

}  // namespace mp
