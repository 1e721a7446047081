#pragma once
// The all-pairs search behind compute_similarity: every unordered pair of
// frames within the threshold, found exactly. Cheap lower bounds (boxes of a
// k-d tree over an orthogonal projection of a Euclidean embedding that never
// overestimates the distance, the projection itself, the embedding) prune
// almost all pairs before the exact distance is taken, in batches.
#include <cstdint>
#include <vector>

#include "common/progress.h"
#include "similarity/pose_features.h"
#include "similarity/similarity.h"

namespace mp {

struct SimilarPair {
  std::int32_t a, b;  // database frames, a != b
  float distance;     // D(a, b) [weighted rad]
};

struct PairSearchInput {
  const PoseFeatures* features;     // all database frames
  const std::vector<int>* take_of;  // take of every frame
  double threshold;                 // D <= threshold is similar
  int exclude_window;               // same-take pairs with |a - b| <= this are skipped
  int threads;
  // Per frame 1 when its pairs are wanted; null = all. When set, exactly the
  // pairs with at least one wanted end are found (each once).
  const std::vector<std::uint8_t>* wanted = nullptr;
};

// One list of pairs per worker (each unordered pair once), all pairs or
// those of the wanted frames.
std::vector<std::vector<SimilarPair>> find_similar_pairs(const PairSearchInput& input, Progress* progress,
                                                         SimilarityStats* stats = nullptr);

// Every pair compared exactly (the reference for tests and benchmarks).
std::vector<std::vector<SimilarPair>> find_similar_pairs_brute_force(const PairSearchInput& input,
                                                                     Progress* progress);

}  // namespace mp
