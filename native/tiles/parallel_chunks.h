#pragma once
// The tile build's deterministic fork-join (symmetric copies, thinning's
// sort, assembly) is common/parallel.h's parallel_chunks: [0, n) cut into
// chunks fixed by n and chunks alone, so a body that writes only its own
// piece gives the same bytes whatever the threads do. On top of it, here,
// the tile build's thread count and a parallel sort.
#include <algorithm>
#include <cstddef>
#include <vector>

#include "common/parallel.h"

namespace mp {

// Worker threads for a TileParams::threads value (0 = all cores).
inline int tile_threads(int asked) { return thread_count(asked); }

// std::sort of `items` by a strict total order `less` (no two items equal,
// so the result is the one order whatever the split): the chunks are sorted
// in parallel and merged in chunk order.
template <class T, class Less>
void parallel_sort(std::vector<T>& items, int threads, Less less) {
  const int chunks = items.size() < 65536 ? 1 : std::max(1, threads);
  parallel_chunks(items.size(), chunks, [&](int, size_t begin, size_t end) {
    std::sort(items.begin() + static_cast<std::ptrdiff_t>(begin), items.begin() + static_cast<std::ptrdiff_t>(end), less);
  });
  for (int c = 1; c < chunks; ++c)
    std::inplace_merge(items.begin(), items.begin() + static_cast<std::ptrdiff_t>(chunk_begin(items.size(), chunks, c)),
                       items.begin() + static_cast<std::ptrdiff_t>(chunk_begin(items.size(), chunks, c + 1)), less);
}

}  // namespace mp
