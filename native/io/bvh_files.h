#pragma once
// Loading many BVH takes into one database.
#include <cstddef>
#include <functional>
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

// One take of a list read with the per-file options: a file read or the
// parse of a text already in memory (io/bvh_texts.h).
using BvhTakeRead = std::function<Database(std::size_t, const BvhOptions&)>;

// load_bvh_files with take i read by read(i, ...); `names` (one per take)
// only size the list. The one place the loading rules live.
Database load_bvh_takes(const std::vector<std::string>& names, const LoadOptions& options, const BvhTakeRead& read);

// Runs work(i, options) for every file i of `paths`, files in parallel (one
// per thread, the motion of each then parsed on one thread) when there are
// several. Throws, once the threads are done, the error of the first file
// (in order) whose work threw; files after it may be left unread.
void for_each_bvh_file(const std::vector<std::string>& paths, const BvhOptions& options,
                       const std::function<void(std::size_t, const BvhOptions&)>& work);

}  // namespace mp
