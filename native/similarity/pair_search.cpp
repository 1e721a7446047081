#include "similarity/pair_search.h"

#include <algorithm>
#include <chrono>
#include <atomic>
#include <cmath>
#include <exception>
#include <functional>
#include <thread>

#include "similarity/bound_embedding.h"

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

PoseFeatures permuted_rows(const PoseFeatures& f, const std::vector<int>& order) {
  PoseFeatures out = f;
  const size_t K = f.joints.size();
  for (size_t i = 0; i < order.size(); ++i) {
    const int r = order[i];
    std::copy_n(f.rotation(r), 4 * K, out.rotations.data() + i * 4 * K);
    std::copy_n(f.angular_velocity(r), 3 * K, out.angular_velocities.data() + i * 3 * K);
    std::copy_n(f.root_velocity(r), 3, out.root_velocities.data() + i * 3);
  }
  return out;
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

std::vector<std::vector<SimilarPair>> find_similar_pairs(const PairSearchInput& in, Progress* progress,
                                                         SimilarityStats* stats) {
  const PoseFeatures& features = *in.features;
  const int frames = features.frames;
  const int threads = std::max(1, in.threads);
  std::vector<std::vector<SimilarPair>> parts(static_cast<size_t>(threads));
  if (frames < 2) return parts;
  report_progress(progress, "similarity: bounds", 0.0);
  const auto t0 = std::chrono::steady_clock::now();
  const BoundEmbedding bounds = build_bound_embedding(features, threads);
  // The features in the sorted row order: the exact distances of a row's
  // candidates then read neighbouring memory (same values, same arithmetic
  // as the brute force, so the same results bit for bit).
  const PoseFeatures sorted = permuted_rows(features, bounds.order);
  const auto t1 = std::chrono::steady_clock::now();
  check_cancelled(progress);

  const double limit2 = in.threshold * in.threshold;
  // The bounds are computed from the same features; the small margins keep
  // rounding from ever pruning a pair that the exact distance would accept.
  const double bound_limit2 = limit2 * (1.0 + 1e-9) + 1e-12;
  const double proj_limit = (std::sqrt(bound_limit2) + bounds.float_error) * (1.0 + 1e-5);
  const float proj_limit_f = static_cast<float>(proj_limit);
  const float proj_limit2_f = static_cast<float>(proj_limit * proj_limit);
  const int M = BoundEmbedding::kProjected;
  const int E = bounds.dims;
  const float* axis0 = bounds.projected_axis(0);
  std::atomic<long long> window_pairs{0}, projected_pairs{0}, embedded_pairs{0};
  parallel_chunks(threads, frames, 32, progress, "similarity: pairs", [&](int worker, int begin, int end) {
    auto& out = parts[worker];
    constexpr int kBlock = 256;
    float acc[kBlock];
    long long n_window = 0, n_projected = 0, n_embedded = 0;
    for (int i = begin; i < end; ++i) {
      // Candidates: later rows whose first coordinate is within the limit.
      const int j_end = static_cast<int>(std::upper_bound(axis0 + i + 1, axis0 + frames, axis0[i] + proj_limit_f) - axis0);
      n_window += j_end - i - 1;
      const double* xi = bounds.embedded_row(i);
      const int a = bounds.order[i];
      for (int j0 = i + 1; j0 < j_end; j0 += kBlock) {
        const int n = std::min(kBlock, j_end - j0);
        for (int t = 0; t < n; ++t) acc[t] = 0.0f;
        for (int d = 0; d < M; ++d) {
          const float* col = bounds.projected_axis(d) + j0;
          const float c = bounds.projected_axis(d)[i];
          for (int t = 0; t < n; ++t) {
            const float u = col[t] - c;
            acc[t] += u * u;
          }
        }
        for (int t = 0; t < n; ++t) {
          if (acc[t] > proj_limit2_f) continue;
          ++n_projected;
          const int j = j0 + t;
          const double* xj = bounds.embedded_row(j);
          double full = 0;
          for (int d = 0; d < E; ++d) {
            const double u = xj[d] - xi[d];
            full += u * u;
          }
          if (full > bound_limit2) continue;
          ++n_embedded;
          const int b = bounds.order[j];
          if (excluded(in, a, b)) continue;
          const double d2 = feature_distance2(sorted, i, j, limit2);
          if (d2 <= limit2) out.push_back({std::min(a, b), std::max(a, b), static_cast<float>(std::sqrt(d2))});
        }
      }
    }
    window_pairs += n_window;
    projected_pairs += n_projected;
    embedded_pairs += n_embedded;
  });
  if (stats) {
    stats->window_pairs = window_pairs;
    stats->projected_survivors = projected_pairs;
    stats->embedded_survivors = embedded_pairs;
    stats->joints_using_abs = bounds.joints_using_abs;
    stats->seconds_bounds = std::chrono::duration<double>(t1 - t0).count();
    stats->seconds_pairs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  }
  return parts;
}

}  // namespace mp
