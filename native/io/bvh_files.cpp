#include "io/bvh_files.h"

#include <algorithm>
#include <limits>

#include "common/error.h"
#include "common/limits.h"
#include "common/parallel.h"
#include "common/text.h"

namespace mp {

void for_each_bvh_file(const std::vector<std::string>& paths, const BvhOptions& options,
                       const std::function<void(std::size_t, const BvhOptions&)>& work) {
  require(paths.size() <= static_cast<std::size_t>(std::numeric_limits<int>::max()),
          std::to_string(paths.size()) + " BVH files in one call, more than " +
              std::to_string(std::numeric_limits<int>::max()) + "; load fewer at a time");
  const int files = static_cast<int>(paths.size());
  const int workers = std::min(thread_count(0), files);
  BvhOptions per_file = options;
  if (workers > 1) per_file.threads = 1;  // parallel across files instead of inside one
  // The files are taken in order by whichever thread is free; the error of
  // the first failed file in the list is the one reported.
  parallel_tasks(workers, files, [&](int i, int) { work(static_cast<std::size_t>(i), per_file); });
}

Database load_bvh_files(const std::vector<std::string>& paths, const LoadOptions& options) {
  return load_bvh_takes(paths, options,
                        [&](size_t i, const BvhOptions& per_file) { return read_bvh(paths[i], per_file); });
}

Database load_bvh_takes(const std::vector<std::string>& paths, const LoadOptions& options, const BvhTakeRead& read) {
  require(!paths.empty(), "no BVH files given");
  // 0 = keep the files' rate; anything else must be a usable rate (NaN or
  // -1 must not silently mean "no resampling").
  if (options.target_fps != 0.0 && !(options.target_fps > 0.0 && options.target_fps <= limits::kMaxFps))
    fail("target frame rate " + short_number(options.target_fps) + " must be positive and at most " +
         short_number(limits::kMaxFps) + " fps (or 0 to keep the files' rate)");
  std::vector<Database> parts(paths.size());
  for_each_bvh_file(paths, options.bvh, [&](size_t i, const BvhOptions& per_file) {
    parts[i] = read(i, per_file);
    if (options.target_fps > 0.0) parts[i] = resample(parts[i], options.target_fps);
  });
  Database db = std::move(parts[0]);
  for (size_t i = 1; i < parts.size(); ++i) db.append(parts[i]);
  return db;
}

}  // namespace mp
