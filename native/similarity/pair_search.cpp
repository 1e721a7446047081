#include "similarity/pair_search.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <functional>
#include <thread>

namespace mp {

namespace {

// Runs body(worker, begin, end) over [0, items) in chunks handed out by an
// atomic counter. Worker 0 reports progress; cancellation and exceptions
// stop every worker and are rethrown here.
void parallel_chunks(int threads, int items, int chunk, Progress* progress, const char* stage,
                     const std::function<void(int, int, int)>& body) {
  std::atomic<int> next{0};
  std::atomic<bool> stop{false};
  std::vector<std::exception_ptr> errors(static_cast<size_t>(threads));
  auto run = [&](int worker) {
    try {
      for (;;) {
        if (stop.load(std::memory_order_relaxed)) return;
        const int begin = next.fetch_add(chunk);
        if (begin >= items) return;
        body(worker, begin, std::min(items, begin + chunk));
        if (worker == 0 && progress) {
          report_progress(progress, stage, std::min(1.0, static_cast<double>(begin + chunk) / items));
          check_cancelled(progress);
        }
      }
    } catch (...) {
      errors[worker] = std::current_exception();
      stop = true;
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(run, t);
  run(0);
  for (auto& th : pool) th.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

bool excluded(const PairSearchInput& in, int a, int b) {
  if (a == b) return true;
  return in.exclude_window > 0 && (*in.take_of)[a] == (*in.take_of)[b] && std::abs(a - b) <= in.exclude_window;
}

}  // namespace

std::vector<std::vector<SimilarPair>> find_similar_pairs_brute_force(const PairSearchInput& in, Progress* progress) {
  const int frames = in.features->frames;
  const int threads = std::max(1, in.threads);
  const double limit2 = in.threshold * in.threshold;
  std::vector<std::vector<SimilarPair>> parts(static_cast<size_t>(threads));
  parallel_chunks(threads, frames, 64, progress, "similarity: pairs", [&](int worker, int begin, int end) {
    for (int a = begin; a < end; ++a) {
      for (int b = a + 1; b < frames; ++b) {
        if (excluded(in, a, b)) continue;
        const double d2 = feature_distance2(*in.features, a, b, limit2);
        if (d2 <= limit2) parts[worker].push_back({a, b, static_cast<float>(std::sqrt(d2))});
      }
    }
  });
  return parts;
}

std::vector<std::vector<SimilarPair>> find_similar_pairs(const PairSearchInput& in, Progress* progress) {
  return find_similar_pairs_brute_force(in, progress);
}

}  // namespace mp
