#pragma once
// A Euclidean embedding of the pose features whose distances never exceed
// the similarity distance D (similarity.h), and its projection on the main
// principal axes, rows in the order of a k-d tree over the projection
// (frame_tree.h: boxes around groups of rows). Because
//   |P(a) - P(b)| <= |X(a) - X(b)| <= D(a, b)
// (an orthogonal projection never lengthens a vector), a pair whose
// projected or embedded distance exceeds the threshold cannot be similar,
// so the search may skip it without losing exactness.
//
// Why |X(a) - X(b)| <= D(a, b): the angle term theta^2 >= 4 |q_a -/+ q_b|^2
// for the nearer sign (theta = 2 phi, chord = 2 sin(phi / 2) <= phi), and
// the velocity terms are Euclidean already. Quaternion signs are fixed per
// joint towards the joint's mean rotation; when every frame of a joint lies
// within 90 degrees of that mean, any two frames are within 180 degrees of
// each other, so the fixed signs are the nearer ones. Joints that roam
// further use |components| after rotating by the mean, which is a lower
// bound for either sign.
#include <vector>

#include "similarity/frame_tree.h"
#include "similarity/pose_features.h"

namespace mp {

struct BoundEmbedding {
  static constexpr int kProjected = 16;  // principal axes kept (fewer if dims is smaller; padded with 0)
  static constexpr int kLeafRows = 32;   // rows per tree leaf (at most)
  int frames = 0;
  int dims = 0;                   // embedding dimension: 7 per joint + 3
  std::vector<int> order;         // row i holds feature row order[i] (= tree.order)
  FrameTree tree;                 // over the projected rows, in this row order
  // kProjected x frames, axis-major (structure of arrays, so the scan
  // compares one row with a block of rows in SIMD lanes), tree order, in
  // float: `float_error` bounds how much float rounding can shrink the
  // projected distance of any pair [same unit as D].
  std::vector<float> projected;
  double float_error = 0;
  std::vector<double> embedded;   // frames x dims, tree order
  int joints_using_abs = 0;       // joints whose rotations roam beyond 90 degrees of their mean

  const float* projected_axis(int d) const { return projected.data() + static_cast<size_t>(d) * frames; }
  const double* embedded_row(int i) const { return embedded.data() + static_cast<size_t>(i) * dims; }
};

BoundEmbedding build_bound_embedding(const PoseFeatures& features, int threads);

}  // namespace mp
