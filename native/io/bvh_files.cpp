#include "io/bvh_files.h"

#include <algorithm>
#include <atomic>
#include <thread>

#include "common/error.h"
#include "common/limits.h"
#include "common/text.h"

namespace mp {

void for_each_bvh_file(const std::vector<std::string>& paths, const BvhOptions& options,
                       const std::function<void(std::size_t, const BvhOptions&)>& work) {
  std::vector<std::string> errors(paths.size());
  std::atomic<size_t> next{0};
  BvhOptions per_file = options;
  const int hw = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  const int workers = std::min<int>(hw, static_cast<int>(paths.size()));
  if (workers > 1) per_file.threads = 1;  // parallel across files instead of inside one
  auto loop = [&]() {
    for (size_t i = next++; i < paths.size(); i = next++) {
      try {
        work(i, per_file);
      } catch (const std::exception& e) {
        errors[i] = e.what();
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < workers; ++t) pool.emplace_back(loop);
  for (auto& th : pool) th.join();
  for (const std::string& e : errors) {
    if (!e.empty()) fail(e);
  }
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
