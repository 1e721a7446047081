#include "similarity/similarity.h"

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>

#include "common/error.h"
#include "common/parallel.h"
#include "similarity/pair_search.h"
#include "similarity/pose_features.h"

namespace mp {

double SimilarityIndex::distance_if_neighbour(int f, int other) const {
  const std::int32_t* begin = neighbours_of(f);
  const std::int32_t* end = begin + neighbour_count(f);
  const std::int32_t* it = std::lower_bound(begin, end, other);
  if (it == end || *it != other) return -1.0;
  return distances[static_cast<size_t>(it - neighbours.data())];
}

int SimilarityIndex::listed_count() const {
  if (listed.empty()) return frame_count();
  return static_cast<int>(std::count(listed.begin(), listed.end(), std::uint8_t{1}));
}

namespace {

// body(begin, end) over contiguous ranges of [0, rows), one range per
// thread, no thread for fewer than 2,048 rows.
template <typename Fn>
void parallel_rows(int threads, int rows, Fn&& body) {
  threads = std::max(1, std::min(threads, rows / 2048 + 1));
  parallel_chunks(static_cast<size_t>(rows), threads, [&](int, size_t begin, size_t end) {
    body(static_cast<int>(begin), static_cast<int>(end));
  });
}

// CSR rows before top_k.
struct Rows {
  std::vector<std::int64_t> offsets;
  std::vector<std::int32_t> neighbours;
  std::vector<float> distances;
};

// Every row from unordered pairs, sorted by neighbour. No per-row sort: the
// pairs are first grouped by one end (unsorted rows), then that grouping is
// transposed by reading its rows in increasing frame order, which appends to
// every output row in increasing neighbour order. Each pass runs in parallel
// over ranges of destination rows (every worker reads everything, writes
// only its rows).
Rows all_rows(int frames, const std::vector<std::vector<SimilarPair>>& parts, int threads) {
  std::vector<std::int64_t> offsets(static_cast<size_t>(frames) + 1, 0);
  parallel_rows(threads, frames, [&](int begin, int end) {
    for (const auto& part : parts) {
      for (const SimilarPair& p : part) {
        if (p.a >= begin && p.a < end) ++offsets[p.a + 1];
        if (p.b >= begin && p.b < end) ++offsets[p.b + 1];
      }
    }
  });
  for (int f = 0; f < frames; ++f) offsets[f + 1] += offsets[f];
  std::vector<std::pair<std::int32_t, float>> grouped(static_cast<size_t>(offsets.back()));
  parallel_rows(threads, frames, [&](int begin, int end) {
    std::vector<std::int64_t> fill(offsets.begin() + begin, offsets.begin() + end);
    for (const auto& part : parts) {
      for (const SimilarPair& p : part) {
        if (p.a >= begin && p.a < end) grouped[fill[p.a - begin]++] = {p.b, p.distance};
        if (p.b >= begin && p.b < end) grouped[fill[p.b - begin]++] = {p.a, p.distance};
      }
    }
  });
  // Transpose: row n of `grouped` holds the frames r similar to n; the
  // relation is symmetric, so row r of the result gets n, in increasing n.
  Rows rows{offsets, std::vector<std::int32_t>(grouped.size()), std::vector<float>(grouped.size())};
  parallel_rows(threads, frames, [&](int begin, int end) {
    std::vector<std::int64_t> fill(offsets.begin() + begin, offsets.begin() + end);
    for (int n = 0; n < frames; ++n) {
      for (std::int64_t i = offsets[n]; i < offsets[n + 1]; ++i) {
        const std::int32_t r = grouped[i].first;
        if (r < begin || r >= end) continue;
        const std::int64_t at = fill[r - begin]++;
        rows.neighbours[at] = n;
        rows.distances[at] = grouped[i].second;
      }
    }
  });
  return rows;
}

// The rows of the listed frames only: each pair lands in the row of each
// listed end (the transpose of all_rows needs every row), then each row is
// sorted by neighbour (its neighbours are distinct: each pair comes once).
Rows listed_rows(int frames, const std::vector<std::vector<SimilarPair>>& parts, const std::vector<std::uint8_t>& listed,
                 int threads) {
  Rows rows;
  rows.offsets.assign(static_cast<size_t>(frames) + 1, 0);
  for (const auto& part : parts) {
    for (const SimilarPair& p : part) {
      if (listed[p.a]) ++rows.offsets[p.a + 1];
      if (listed[p.b]) ++rows.offsets[p.b + 1];
    }
  }
  for (int f = 0; f < frames; ++f) rows.offsets[f + 1] += rows.offsets[f];
  std::vector<std::pair<std::int32_t, float>> grouped(static_cast<size_t>(rows.offsets.back()));
  std::vector<std::int64_t> fill(rows.offsets.begin(), rows.offsets.end() - 1);
  for (const auto& part : parts) {
    for (const SimilarPair& p : part) {
      if (listed[p.a]) grouped[fill[p.a]++] = {p.b, p.distance};
      if (listed[p.b]) grouped[fill[p.b]++] = {p.a, p.distance};
    }
  }
  rows.neighbours.resize(grouped.size());
  rows.distances.resize(grouped.size());
  parallel_rows(threads, frames, [&](int begin, int end) {
    for (int f = begin; f < end; ++f) {
      const auto first = grouped.begin() + rows.offsets[f], last = grouped.begin() + rows.offsets[f + 1];
      std::sort(first, last, [](const auto& x, const auto& y) { return x.first < y.first; });
      for (auto it = first; it != last; ++it) {
        const size_t at = static_cast<size_t>(it - grouped.begin());
        rows.neighbours[at] = it->first;
        rows.distances[at] = it->second;
      }
    }
  });
  return rows;
}

// The index of the rows, keeping the top_k nearest of each row when asked.
SimilarityIndex to_index(Rows rows, const SimilarityParams& params, int threads) {
  const int frames = static_cast<int>(rows.offsets.size()) - 1;
  const std::vector<std::int64_t>& offsets = rows.offsets;
  const std::vector<std::int32_t>& neighbours = rows.neighbours;
  const std::vector<float>& distances = rows.distances;
  SimilarityIndex index;
  index.params = params;
  if (params.top_k <= 0) {
    index.offsets = std::move(rows.offsets);
    index.neighbours = std::move(rows.neighbours);
    index.distances = std::move(rows.distances);
    return index;
  }
  // Keep the top_k nearest (distance, then lower frame index) of each row,
  // still in neighbour order.
  index.offsets.assign(static_cast<size_t>(frames) + 1, 0);
  for (int f = 0; f < frames; ++f)
    index.offsets[f + 1] = index.offsets[f] + std::min<std::int64_t>(offsets[f + 1] - offsets[f], params.top_k);
  index.neighbours.resize(static_cast<size_t>(index.offsets.back()));
  index.distances.resize(index.neighbours.size());
  parallel_rows(threads, frames, [&](int begin, int end) {
    std::vector<std::pair<float, std::int32_t>> keys;
    for (int f = begin; f < end; ++f) {
      const std::int64_t first = offsets[f], count = offsets[f + 1] - offsets[f];
      std::int64_t out = index.offsets[f];
      std::pair<float, std::int32_t> kth{INFINITY, INT32_MAX};
      if (count > params.top_k) {
        keys.clear();
        for (std::int64_t i = first; i < first + count; ++i) keys.emplace_back(distances[i], neighbours[i]);
        std::nth_element(keys.begin(), keys.begin() + (params.top_k - 1), keys.end());
        kth = keys[static_cast<size_t>(params.top_k - 1)];
      }
      for (std::int64_t i = first; i < first + count; ++i) {
        if (std::make_pair(distances[i], neighbours[i]) > kth) continue;
        index.neighbours[out] = neighbours[i];
        index.distances[out++] = distances[i];
      }
    }
  });
  return index;
}

// compute_similarity over all rows (listed empty) or the listed ones.
SimilarityIndex similarity_of_rows(const Database& db, const SimilarityParams& params,
                                   const std::vector<std::uint8_t>& listed, Progress* progress) {
  using Clock = std::chrono::steady_clock;
  const SimilarityParams p = resolved_params(db, params);
  const int threads = thread_count(p.threads);
  SimilarityStats stats;
  report_progress(progress, "similarity: features", 0.0);
  auto t0 = Clock::now();
  const PoseFeatures features = compute_pose_features(db, p, nullptr, threads);
  stats.seconds_features = std::chrono::duration<double>(Clock::now() - t0).count();
  check_cancelled(progress);
  std::vector<int> take_of(static_cast<size_t>(db.frame_count()));
  for (size_t t = 0; t < db.takes.size(); ++t)
    for (int i = 0; i < db.takes[t].frame_count; ++i) take_of[db.takes[t].first_frame + i] = static_cast<int>(t);
  PairSearchInput input{&features, &take_of, p.threshold, p.exclude_window, threads, listed.empty() ? nullptr : &listed};
  const auto parts = p.brute_force ? find_similar_pairs_brute_force(input, progress)
                                   : find_similar_pairs(input, progress, &stats);
  report_progress(progress, "similarity: lists", 1.0);
  t0 = Clock::now();
  Rows rows = listed.empty() ? all_rows(db.frame_count(), parts, threads)
                             : listed_rows(db.frame_count(), parts, listed, threads);
  SimilarityIndex index = to_index(std::move(rows), p, threads);
  stats.seconds_lists = std::chrono::duration<double>(Clock::now() - t0).count();
  index.stats = stats;
  index.listed = listed;
  return index;
}

}  // namespace

SimilarityIndex compute_similarity(const Database& db, const SimilarityParams& params, Progress* progress) {
  return similarity_of_rows(db, params, {}, progress);
}

SimilarityIndex compute_similarity_rows(const Database& db, const SimilarityParams& params,
                                        const std::vector<int>& rows, Progress* progress) {
  const int frames = db.frame_count();
  std::vector<std::uint8_t> listed(static_cast<size_t>(frames), 0);
  for (int f : rows) {
    require(f >= 0 && f < frames, "similarity rows: frame " + std::to_string(f) + " is out of range (the database has " +
                                      std::to_string(frames) + " frames)");
    listed[static_cast<size_t>(f)] = 1;
  }
  return similarity_of_rows(db, params, listed, progress);
}

double frame_distance(const Database& db, int a, int b, const SimilarityParams& params) {
  const SimilarityParams p = resolved_params(db, params);
  const std::vector<int> frames{a, b};
  const PoseFeatures f = compute_pose_features(db, p, &frames, 1);
  return std::sqrt(feature_distance2(f, 0, 1, INFINITY));
}

}  // namespace mp
