#pragma once
// A k-d tree over the projected pose coordinates (bound_embedding.h) whose
// nodes carry bounding boxes, so the pair search can skip whole groups of
// frames: the gap between two boxes is a lower bound of the projected
// distance of every pair drawn from them.
//
// In float, the gap is never larger than the pair's own computed difference
// on any axis (box corners are coordinates of member rows and rounding is
// monotone), so a box bound summed over the axes in the pair bound's order
// never exceeds that pair bound: pruning by boxes loses nothing the pair
// bound would keep.
#include <cstddef>
#include <vector>

namespace mp {

struct FrameTree {
  struct Node {
    int begin = 0, end = 0;            // rows [begin, end) in tree order
    int leaf_begin = 0, leaf_end = 0;  // leaves under the node, [leaf_begin, leaf_end)
    int left = -1, right = -1;         // children; -1 for a leaf
  };
  int dims = 0;
  std::vector<int> order;    // tree row i holds input row order[i]
  std::vector<Node> nodes;   // nodes[0] is the root (depth-first order)
  std::vector<int> leaves;   // node index of each leaf, in row order
  std::vector<float> lower;  // nodes x dims box corners
  std::vector<float> upper;

  const float* lower_of(int node) const { return lower.data() + static_cast<std::size_t>(node) * dims; }
  const float* upper_of(int node) const { return upper.data() + static_cast<std::size_t>(node) * dims; }
};

// `points`: rows x dims, row-major. Nodes split at the median of their widest
// axis (ties by row index, so the tree is deterministic) until at most
// `leaf_size` rows are left.
FrameTree build_frame_tree(const std::vector<float>& points, int rows, int dims, int leaf_size);

// Squared gap between two boxes, summed over axes 0.. in order (0 where they
// overlap) [float, the pair bound's unit].
float box_gap2(const FrameTree& tree, int node_a, int node_b);

// Squared gap between a point (dims floats) and a node's box.
float point_box_gap2(const FrameTree& tree, const float* point, int node);

}  // namespace mp
