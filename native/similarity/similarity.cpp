#include "similarity/similarity.h"

#include <algorithm>
#include <cmath>
#include <thread>

#include "common/error.h"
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

namespace {

int thread_count(int requested) {
  if (requested > 0) return requested;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

// Turn unordered pairs (a < b in any order) into the CSR rows of both ends,
// sorted by neighbour, keeping the top_k nearest when asked.
SimilarityIndex to_csr(int frames, const std::vector<std::vector<SimilarPair>>& parts, const SimilarityParams& params) {
  SimilarityIndex index;
  index.params = params;
  index.offsets.assign(static_cast<size_t>(frames) + 1, 0);
  for (const auto& part : parts) {
    for (const SimilarPair& p : part) {
      ++index.offsets[p.a + 1];
      ++index.offsets[p.b + 1];
    }
  }
  for (int f = 0; f < frames; ++f) index.offsets[f + 1] += index.offsets[f];
  std::vector<std::int64_t> fill(index.offsets.begin(), index.offsets.end() - 1);
  index.neighbours.resize(static_cast<size_t>(index.offsets.back()));
  index.distances.resize(index.neighbours.size());
  for (const auto& part : parts) {
    for (const SimilarPair& p : part) {
      index.neighbours[fill[p.a]] = p.b;
      index.distances[fill[p.a]++] = p.distance;
      index.neighbours[fill[p.b]] = p.a;
      index.distances[fill[p.b]++] = p.distance;
    }
  }
  std::vector<std::pair<std::int32_t, float>> row;
  std::int64_t out = 0;
  for (int f = 0; f < frames; ++f) {
    const std::int64_t begin = index.offsets[f], end = index.offsets[f + 1];
    row.clear();
    for (std::int64_t i = begin; i < end; ++i) row.emplace_back(index.neighbours[i], index.distances[i]);
    if (params.top_k > 0 && static_cast<int>(row.size()) > params.top_k) {
      std::nth_element(row.begin(), row.begin() + (params.top_k - 1), row.end(), [](const auto& x, const auto& y) {
        return x.second != y.second ? x.second < y.second : x.first < y.first;
      });
      row.resize(static_cast<size_t>(params.top_k));
    }
    std::sort(row.begin(), row.end());
    index.offsets[f] = out;
    for (const auto& [n, d] : row) {
      index.neighbours[out] = n;
      index.distances[out++] = d;
    }
  }
  index.offsets[frames] = out;
  index.neighbours.resize(static_cast<size_t>(out));
  index.distances.resize(static_cast<size_t>(out));
  index.neighbours.shrink_to_fit();
  index.distances.shrink_to_fit();
  return index;
}

}  // namespace

SimilarityIndex compute_similarity(const Database& db, const SimilarityParams& params, Progress* progress) {
  const SimilarityParams p = resolved_params(db, params);
  const int threads = thread_count(p.threads);
  report_progress(progress, "similarity: features", 0.0);
  const PoseFeatures features = compute_pose_features(db, p, nullptr, threads);
  check_cancelled(progress);
  std::vector<int> take_of(static_cast<size_t>(db.frame_count()));
  for (size_t t = 0; t < db.takes.size(); ++t)
    for (int i = 0; i < db.takes[t].frame_count; ++i) take_of[db.takes[t].first_frame + i] = static_cast<int>(t);
  PairSearchInput input{&features, &take_of, p.threshold, p.exclude_window, threads};
  const auto parts = find_similar_pairs(input, progress);
  report_progress(progress, "similarity: lists", 1.0);
  return to_csr(db.frame_count(), parts, p);
}

double frame_distance(const Database& db, int a, int b, const SimilarityParams& params) {
  const SimilarityParams p = resolved_params(db, params);
  const std::vector<int> frames{a, b};
  const PoseFeatures f = compute_pose_features(db, p, &frames, 1);
  return std::sqrt(feature_distance2(f, 0, 1, INFINITY));
}

}  // namespace mp
