#pragma once
// D(a, b)^2 (similarity.h) for a batch of frame pairs at once, in SIMD lanes:
// the same operations as feature_distance2 lane by lane, so every sum is
// bit-identical to it. There is no early exit per pair: a pair that
// feature_distance2 stops early on (its partial sum above the limit) gets a
// full sum above the limit too, because adding a non-negative term never
// lowers a floating-point sum; a pair it does not stop on gets the same sum.
#include <cstdint>

#include "similarity/pose_features.h"

namespace mp {

// out[i] = D(first[i], second[i])^2 over feature rows, for i < count. The
// first row of each pair must be the lower database frame (the distance is
// symmetric only to the last bit; the reference takes the lower frame first).
void feature_distances2(const PoseFeatures& f, const std::int32_t* first, const std::int32_t* second, int count,
                        double* out);

}  // namespace mp
