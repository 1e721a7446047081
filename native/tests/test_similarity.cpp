// Similarity: the pruned search equals brute force on real Bandai data (with
// and without exclusion windows), the CSR invariants hold, and frame_distance
// agrees with the lists; the k-d tree's box bounds never exceed the float
// pair bound of any pair they stand for.
#include <cmath>
#include <fstream>
#include <random>

#include "check.h"
#include "io/bvh.h"
#include "mocap_dir.h"
#include "similarity/frame_tree.h"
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

namespace {

// Every third frame of the first take, a stretch of the second and a few
// frames near the others' ends: wanted rows that meet (pairs of two wanted
// frames) and rows alone.
std::vector<int> some_rows(const Database& db) {
  std::vector<int> rows;
  for (int f = 0; f < db.takes[0].frame_count; f += 3) rows.push_back(f);
  for (int f = 0; f < 40; ++f) rows.push_back(db.takes[1].first_frame + 100 + f);
  for (size_t t = 2; t < db.takes.size(); ++t) rows.push_back(db.takes[t].first_frame + db.takes[t].frame_count - 2);
  rows.push_back(rows.front());  // a repeat changes nothing
  return rows;
}

// The rows' lists of an index of some rows equal the full index's, every
// other row is empty.
void check_rows_match(const SimilarityIndex& full, const SimilarityIndex& some, const std::vector<int>& rows) {
  std::vector<char> wanted(static_cast<size_t>(full.frame_count()), 0);
  for (int f : rows) wanted[f] = 1;
  CHECK(some.frame_count() == full.frame_count());
  std::int64_t listed_pairs = 0;
  for (int f = 0; f < full.frame_count(); ++f) {
    CHECK(some.row_listed(f) == (wanted[f] != 0));
    if (!wanted[f]) {
      CHECK(some.neighbour_count(f) == 0);
      continue;
    }
    listed_pairs += full.neighbour_count(f);
    CHECK(some.neighbour_count(f) == full.neighbour_count(f));
    if (some.neighbour_count(f) != full.neighbour_count(f)) continue;
    for (int i = 0; i < full.neighbour_count(f); ++i) {
      CHECK(some.neighbours_of(f)[i] == full.neighbours_of(f)[i]);
      CHECK(some.distances_of(f)[i] == full.distances_of(f)[i]);
    }
  }
  CHECK(some.pair_count() == listed_pairs);
  CHECK(listed_pairs > static_cast<std::int64_t>(rows.size()));  // not vacuous
}

}  // namespace

TEST(some_rows_equal_the_full_rows) {
  if (!have_mocap()) return;
  const Database db = bandai_sample();
  const std::vector<int> rows = some_rows(db);
  for (int window : {0, 4}) {
    for (int top_k : {0, 5}) {
      SimilarityParams p;
      p.threshold = 0.1;
      p.exclude_window = window;
      p.top_k = top_k;
      p.threads = 2;
      const SimilarityIndex full = compute_similarity(db, p);
      const SimilarityIndex some = compute_similarity_rows(db, p, rows);
      check_rows_match(full, some, rows);
      CHECK(some.listed_count() < full.listed_count());
      CHECK(some.stats.window_pairs < full.stats.window_pairs);  // the search did less
      if (top_k == 0 && window == 4) {
        p.brute_force = true;  // the brute force of some rows against the brute force of all
        check_rows_match(compute_similarity(db, p), compute_similarity_rows(db, p, rows), rows);
      }
    }
  }
  CHECK_THROWS(compute_similarity_rows(db, SimilarityParams{}, {db.frame_count()}), "out of range");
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

// The lemma the box pruning rests on, checked on every pair of leaves of
// random points with duplicates, ties and magnitudes from 1e-30 to 1e30:
// box-to-box <= point-to-box <= the pair's own float sum of squared
// differences (summed over the axes in the same order).
TEST(tree_box_gaps_never_exceed_pair_bounds) {
  std::mt19937 rng(7);
  const int rows = 600, dims = 5;
  std::vector<float> points(static_cast<size_t>(rows) * dims);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
  std::uniform_int_distribution<int> exponent(-30, 30);
  for (int r = 0; r < rows; ++r) {
    for (int d = 0; d < dims; ++d) {
      const float scale = r % 3 == 0 ? std::pow(10.0f, static_cast<float>(exponent(rng))) : 1.0f;
      points[static_cast<size_t>(r) * dims + d] = r % 5 == 4 ? points[static_cast<size_t>(r - 1) * dims + d]
                                                             : unit(rng) * scale;
    }
  }
  const FrameTree tree = build_frame_tree(points, rows, dims, 8);
  CHECK(static_cast<int>(tree.order.size()) == rows);
  CHECK(tree.leaves.size() > 40);
  auto at = [&](int tree_row) { return points.data() + static_cast<size_t>(tree.order[tree_row]) * dims; };
  long long checked = 0;
  for (int la : tree.leaves) {
    for (int lb : tree.leaves) {
      const float boxes = box_gap2(tree, la, lb);
      for (int i = tree.nodes[la].begin; i < tree.nodes[la].end; ++i) {
        const float to_box = point_box_gap2(tree, at(i), lb);
        CHECK(boxes <= to_box);
        for (int j = tree.nodes[lb].begin; j < tree.nodes[lb].end; ++j) {
          float pair = 0.0f;
          for (int d = 0; d < dims; ++d) {
            const float u = at(j)[d] - at(i)[d];
            pair += u * u;
          }
          CHECK(to_box <= pair);
          ++checked;
        }
      }
    }
  }
  CHECK(checked == static_cast<long long>(rows) * rows);
}
