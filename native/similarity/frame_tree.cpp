#include "similarity/frame_tree.h"

#include <algorithm>
#include <numeric>

namespace mp {

namespace {

struct Builder {
  const std::vector<float>& points;
  int dims;
  int leaf_size;
  FrameTree& tree;

  float coordinate(int row, int d) const { return points[static_cast<size_t>(row) * dims + d]; }

  // Box of rows [begin, end) in tree order, appended for node `n`.
  void set_box(int n, int begin, int end) {
    float* lo = tree.lower.data() + static_cast<size_t>(n) * dims;
    float* hi = tree.upper.data() + static_cast<size_t>(n) * dims;
    for (int d = 0; d < dims; ++d) lo[d] = hi[d] = coordinate(tree.order[begin], d);
    for (int i = begin + 1; i < end; ++i) {
      for (int d = 0; d < dims; ++d) {
        const float c = coordinate(tree.order[i], d);
        lo[d] = std::min(lo[d], c);
        hi[d] = std::max(hi[d], c);
      }
    }
  }

  int widest_axis(int n) const {
    int axis = 0;
    float widest = -1;
    for (int d = 0; d < dims; ++d) {
      const float w = tree.upper_of(n)[d] - tree.lower_of(n)[d];
      if (w > widest) widest = w, axis = d;
    }
    return axis;
  }

  int build(int begin, int end) {
    const int n = static_cast<int>(tree.nodes.size());
    tree.nodes.push_back({begin, end, 0, 0, -1, -1});
    tree.lower.resize(tree.lower.size() + dims);
    tree.upper.resize(tree.upper.size() + dims);
    set_box(n, begin, end);
    if (end - begin <= leaf_size) {
      tree.nodes[n].leaf_begin = static_cast<int>(tree.leaves.size());
      tree.leaves.push_back(n);
      tree.nodes[n].leaf_end = static_cast<int>(tree.leaves.size());
      return n;
    }
    const int axis = widest_axis(n);
    const int mid = begin + (end - begin) / 2;
    std::nth_element(tree.order.begin() + begin, tree.order.begin() + mid, tree.order.begin() + end, [&](int a, int b) {
      const float ca = coordinate(a, axis), cb = coordinate(b, axis);
      return ca != cb ? ca < cb : a < b;
    });
    tree.nodes[n].leaf_begin = static_cast<int>(tree.leaves.size());
    const int left = build(begin, mid);
    const int right = build(mid, end);
    tree.nodes[n].left = left;
    tree.nodes[n].right = right;
    tree.nodes[n].leaf_end = static_cast<int>(tree.leaves.size());
    return n;
  }
};

}  // namespace

FrameTree build_frame_tree(const std::vector<float>& points, int rows, int dims, int leaf_size) {
  FrameTree tree;
  tree.dims = dims;
  tree.order.resize(static_cast<size_t>(rows));
  std::iota(tree.order.begin(), tree.order.end(), 0);
  if (rows == 0) return tree;
  Builder{points, dims, std::max(1, leaf_size), tree}.build(0, rows);
  return tree;
}

float box_gap2(const FrameTree& tree, int node_a, int node_b) {
  const float* alo = tree.lower_of(node_a);
  const float* ahi = tree.upper_of(node_a);
  const float* blo = tree.lower_of(node_b);
  const float* bhi = tree.upper_of(node_b);
  float sum = 0.0f;
  for (int d = 0; d < tree.dims; ++d) {
    const float gap = std::max({0.0f, blo[d] - ahi[d], alo[d] - bhi[d]});
    sum += gap * gap;
  }
  return sum;
}

float point_box_gap2(const FrameTree& tree, const float* point, int node) {
  const float* lo = tree.lower_of(node);
  const float* hi = tree.upper_of(node);
  float sum = 0.0f;
  for (int d = 0; d < tree.dims; ++d) {
    const float gap = std::max({0.0f, lo[d] - point[d], point[d] - hi[d]});
    sum += gap * gap;
  }
  return sum;
}

}  // namespace mp
