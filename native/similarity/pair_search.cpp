#include "similarity/pair_search.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>

#include "common/parallel.h"
#include "similarity/bound_embedding.h"
#include "similarity/distance_batch.h"
#include "similarity/frame_tree.h"

namespace mp {

namespace {

// Runs body(worker, begin, end) over [0, items) in chunks of `chunk`, taken
// in order by whichever worker is free (common/parallel.h). Worker 0 reports
// progress; a cancellation or an exception stops the chunks after it and is
// rethrown here.
void chunks_on_threads(int threads, int items, int chunk, Progress* progress, const char* stage,
                       const std::function<void(int, int, int)>& body) {
  const int tasks = items <= 0 ? 0 : (items - 1) / chunk + 1;
  parallel_tasks(threads, tasks, [&](int task, int worker) {
    const int begin = task * chunk;
    body(worker, begin, std::min(items, begin + chunk));
    if (worker == 0 && progress) {
      report_progress(progress, stage, std::min(1.0, static_cast<double>(begin + chunk) / items));
      check_cancelled(progress);
    }
  });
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
  if (in.wanted && !(*in.wanted)[a] && !(*in.wanted)[b]) return true;
  return in.exclude_window > 0 && (*in.take_of)[a] == (*in.take_of)[b] && std::abs(a - b) <= in.exclude_window;
}

}  // namespace

std::vector<std::vector<SimilarPair>> find_similar_pairs_brute_force(const PairSearchInput& in, Progress* progress) {
  const int frames = in.features->frames;
  const int threads = std::max(1, in.threads);
  const double limit2 = in.threshold * in.threshold;
  std::vector<std::vector<SimilarPair>> parts(static_cast<size_t>(threads));
  chunks_on_threads(threads, frames, 64, progress, "similarity: pairs", [&](int worker, int begin, int end) {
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

namespace {

// The bound limits: the bounds are computed from the same features; the
// small margins keep rounding from ever pruning a pair that the exact
// distance would accept.
struct Limits {
  double exact2;     // D^2 <= this is similar
  double embedded2;  // embedding bound above this: pruned
  float projected2;  // float projected (and box) bound above this: pruned
};

Limits limits_for(double threshold, const BoundEmbedding& bounds) {
  Limits l;
  l.exact2 = threshold * threshold;
  l.embedded2 = l.exact2 * (1.0 + 1e-9) + 1e-12;
  const double projected = (std::sqrt(l.embedded2) + bounds.float_error) * (1.0 + 1e-5);
  l.projected2 = static_cast<float>(projected * projected);
  return l;
}

struct SearchCounts {
  long long window = 0, projected = 0, embedded = 0;
};

// Leaves at or after `first` whose box is within the limit of leaf `leaf`'s box.
void candidate_leaves(const FrameTree& tree, int leaf, int first, float limit2, std::vector<int>& stack,
                      std::vector<int>& out) {
  out.clear();
  const int own = tree.leaves[leaf];
  stack.assign(1, 0);
  while (!stack.empty()) {
    const int n = stack.back();
    stack.pop_back();
    const FrameTree::Node& node = tree.nodes[n];
    if (node.leaf_end <= first) continue;
    if (box_gap2(tree, n, own) > limit2) continue;
    if (node.left < 0) {
      out.push_back(node.leaf_begin);
    } else {
      stack.push_back(node.right);
      stack.push_back(node.left);
    }
  }
}

// The work of one worker: rows of whole leaves against their candidate
// leaves, each unordered pair once (later rows of the own leaf, all rows of
// later leaves). With wanted frames (`wanted` in tree order, else null) only
// wanted rows search, against every leaf: a pair of two wanted rows is kept
// from its earlier row (tree order), a pair with one from the wanted row.
class LeafSearch {
 public:
  LeafSearch(const PairSearchInput& in, const BoundEmbedding& bounds, const PoseFeatures& sorted, const Limits& limits,
             const std::vector<std::uint8_t>* wanted)
      : in_(in), bounds_(bounds), tree_(bounds.tree), sorted_(sorted), limits_(limits), wanted_(wanted) {}

  void run(int leaf, std::vector<SimilarPair>& out, SearchCounts& counts) {
    const FrameTree::Node& own = tree_.nodes[tree_.leaves[leaf]];
    if (wanted_ && std::none_of(wanted_->begin() + own.begin, wanted_->begin() + own.end, [](std::uint8_t w) { return w; }))
      return;
    candidate_leaves(tree_, leaf, wanted_ ? 0 : leaf, limits_.projected2, stack_, leaves_);
    for (int i = own.begin; i < own.end; ++i) {
      if (wanted_ && !(*wanted_)[i]) continue;
      collect_candidates(i, leaf, counts);
      keep_similar(i, out);
    }
  }

 private:
  static constexpr int M = BoundEmbedding::kProjected;

  // Rows j after i that pass the box, projected and embedded bounds and are
  // not excluded, into candidates_.
  void collect_candidates(int i, int leaf, SearchCounts& counts) {
    float point[M];
    for (int d = 0; d < M; ++d) point[d] = bounds_.projected_axis(d)[i];
    const double* xi = bounds_.embedded_row(i);
    const int a = bounds_.order[i];
    candidates_.clear();
    for (int m : leaves_) {
      const int node = tree_.leaves[m];
      if (m != leaf && point_box_gap2(tree_, point, node) > limits_.projected2) continue;
      const int j0 = m == leaf && !wanted_ ? i + 1 : tree_.nodes[node].begin;
      const int n = tree_.nodes[node].end - j0;
      if (n <= 0) continue;
      counts.window += n;
      projected_bounds(point, j0, n);
      for (int t = 0; t < n; ++t) {
        if (acc_[t] > limits_.projected2) continue;
        const int j = j0 + t;
        if (wanted_ && (j == i || ((*wanted_)[j] && j < i))) continue;  // itself, or kept from row j
        ++counts.projected;
        if (embedded_distance2(xi, bounds_.embedded_row(j)) > limits_.embedded2) continue;
        ++counts.embedded;
        if (excluded(in_, a, bounds_.order[j])) continue;
        candidates_.push_back(j);
      }
    }
  }

  // acc_[t] = projected bound^2 of row `point` and row j0 + t, in float lanes.
  void projected_bounds(const float* point, int j0, int n) {
    acc_.assign(static_cast<size_t>(n), 0.0f);
    float* acc = acc_.data();
    for (int d = 0; d < M; ++d) {
      const float* col = bounds_.projected_axis(d) + j0;
      const float c = point[d];
      for (int t = 0; t < n; ++t) {
        const float u = col[t] - c;
        acc[t] += u * u;
      }
    }
  }

  // Four running sums, so the additions need not wait for each other (the
  // order differs from a plain sum by far less than the limit's margin).
  double embedded_distance2(const double* xi, const double* xj) const {
    double s[4] = {0, 0, 0, 0};
    const int E = bounds_.dims;
    int d = 0;
    for (; d + 4 <= E; d += 4)
      for (int c = 0; c < 4; ++c) {
        const double u = xj[d + c] - xi[d + c];
        s[c] += u * u;
      }
    for (; d < E; ++d) {
      const double u = xj[d] - xi[d];
      s[0] += u * u;
    }
    return (s[0] + s[1]) + (s[2] + s[3]);
  }

  // Exact distances of row i and its candidates (lower database frame
  // first, as the reference computes them); the similar ones into out.
  void keep_similar(int i, std::vector<SimilarPair>& out) {
    const size_t n = candidates_.size();
    if (n == 0) return;
    first_.resize(n);
    second_.resize(n);
    d2_.resize(n);
    const int a = bounds_.order[i];
    for (size_t c = 0; c < n; ++c) {
      const int j = candidates_[c];
      const bool i_first = a < bounds_.order[j];
      first_[c] = i_first ? i : j;
      second_[c] = i_first ? j : i;
    }
    feature_distances2(sorted_, first_.data(), second_.data(), static_cast<int>(n), d2_.data());
    for (size_t c = 0; c < n; ++c) {
      if (d2_[c] > limits_.exact2) continue;
      const int b = bounds_.order[candidates_[c]];
      out.push_back({std::min(a, b), std::max(a, b), static_cast<float>(std::sqrt(d2_[c]))});
    }
  }

  const PairSearchInput& in_;
  const BoundEmbedding& bounds_;
  const FrameTree& tree_;
  const PoseFeatures& sorted_;
  const Limits limits_;
  const std::vector<std::uint8_t>* wanted_;
  std::vector<int> stack_, leaves_;
  std::vector<float> acc_;
  std::vector<int> candidates_;
  std::vector<std::int32_t> first_, second_;
  std::vector<double> d2_;
};

}  // namespace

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
  // The features in tree order: a row's candidates then read neighbouring
  // memory (same values, same arithmetic as the brute force).
  const PoseFeatures sorted = permuted_rows(features, bounds.order);
  const auto t1 = std::chrono::steady_clock::now();
  check_cancelled(progress);

  const Limits limits = limits_for(in.threshold, bounds);
  const int leaf_count = static_cast<int>(bounds.tree.leaves.size());
  std::vector<std::uint8_t> wanted_sorted;
  if (in.wanted)
    for (int r : bounds.order) wanted_sorted.push_back((*in.wanted)[static_cast<size_t>(r)]);
  std::vector<SearchCounts> counts(static_cast<size_t>(threads));
  std::vector<LeafSearch> workers;
  for (int t = 0; t < threads; ++t) workers.emplace_back(in, bounds, sorted, limits, in.wanted ? &wanted_sorted : nullptr);
  chunks_on_threads(threads, leaf_count, 1, progress, "similarity: pairs", [&](int worker, int begin, int end) {
    for (int leaf = begin; leaf < end; ++leaf) workers[worker].run(leaf, parts[worker], counts[worker]);
  });
  if (stats) {
    for (const SearchCounts& c : counts) {
      stats->window_pairs += c.window;
      stats->projected_survivors += c.projected;
      stats->embedded_survivors += c.embedded;
    }
    stats->joints_using_abs = bounds.joints_using_abs;
    stats->seconds_bounds = std::chrono::duration<double>(t1 - t0).count();
    stats->seconds_pairs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  }
  return parts;
}

}  // namespace mp
