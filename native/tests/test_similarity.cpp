// Similarity: the pruned search equals brute force on real Bandai data (with
// and without exclusion windows), the CSR invariants hold, and frame_distance
// agrees with the lists.
#include <cmath>
#include <fstream>

#include "check.h"
#include "io/bvh.h"
#include "mocap_dir.h"
#include "similarity/similarity.h"

using namespace mp;

namespace {

Database bandai_sample() {
  const std::string base = mocap_dir() + "/bandai_namco/dataset-2/";
  const char* files[] = {"walk/dataset-2_walk_normal_002.bvh", "walk-turn-left/dataset-2_walk-turn-left_normal_002.bvh",
                         "walk-turn-right/dataset-2_walk-turn-right_normal_002.bvh",
                         "walk/dataset-2_walk_feminine_001.bvh"};
  BvhOptions o;
  o.scale = 0.01;
  Database db = read_bvh(base + files[0], o);
  for (int i = 1; i < 4; ++i) db.append(read_bvh(base + files[i], o));
  return db;
}

// Every real-data test here reads bandai_sample().
bool have_mocap() { return have_mocap_file("bandai_namco/dataset-2/walk/dataset-2_walk_normal_002.bvh"); }

void check_same(const SimilarityIndex& a, const SimilarityIndex& b) {
  CHECK(a.offsets == b.offsets);
  CHECK(a.neighbours == b.neighbours);
  CHECK(a.distances == b.distances);
}

}  // namespace

TEST(pruned_equals_brute_force_on_bandai) {
  if (!have_mocap()) return;
  const Database db = bandai_sample();
  for (double threshold : {0.06, 0.1}) {
    for (int window : {0, 4}) {
      SimilarityParams p;
      p.threshold = threshold;
      p.exclude_window = window;
      p.threads = 2;
      const SimilarityIndex fast = compute_similarity(db, p);
      p.brute_force = true;
      const SimilarityIndex slow = compute_similarity(db, p);
      check_same(fast, slow);
      CHECK(fast.pair_count() > db.frame_count());  // the comparison is not vacuous
      CHECK(fast.stats.embedded_survivors < fast.stats.window_pairs);
    }
  }
}

TEST(csr_invariants_and_frame_distance) {
  if (!have_mocap()) return;
  const Database db = bandai_sample();
  SimilarityParams p;
  p.threshold = 0.08;
  const SimilarityIndex s = compute_similarity(db, p);
  CHECK(s.frame_count() == db.frame_count());
  CHECK(s.offsets.front() == 0);
  CHECK(static_cast<size_t>(s.offsets.back()) == s.neighbours.size());
  for (int f = 0; f < s.frame_count(); ++f) {
    const std::int32_t* n = s.neighbours_of(f);
    for (int i = 0; i < s.neighbour_count(f); ++i) {
      CHECK(n[i] != f);
      if (i > 0) CHECK(n[i - 1] < n[i]);
      CHECK(s.distance_if_neighbour(n[i], f) >= 0);  // symmetric
      CHECK(s.distances_of(f)[i] <= p.threshold);
    }
  }
  for (int f = 0; f < s.frame_count(); f += 97) {
    if (s.neighbour_count(f) == 0) continue;
    const int n = s.neighbours_of(f)[0];
    CHECK_NEAR(frame_distance(db, f, n, p), s.distances_of(f)[0], 1e-6);
  }
  SimilarityParams k = p;
  k.top_k = 2;
  const SimilarityIndex top = compute_similarity(db, k);
  for (int f = 0; f < top.frame_count(); ++f) CHECK(top.neighbour_count(f) <= 2);
}

TEST(bad_parameters) {
  if (!have_mocap()) return;
  const Database db = bandai_sample();
  SimilarityParams p;
  p.threshold = -1;
  CHECK_THROWS(compute_similarity(db, p), "threshold");
  p.threshold = 0.1;
  p.velocity_weight = NAN;
  CHECK_THROWS(compute_similarity(db, p), "velocity_weight");
  CHECK_THROWS(frame_distance(db, 0, db.frame_count(), SimilarityParams{}), "out of range");
}
