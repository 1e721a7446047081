#pragma once
// Deterministic fork-join over an index range for the tile build's stages
// that used to run on one thread (symmetric copies, thinning's sort,
// assembly): [0, n) is cut into `chunks` contiguous pieces of near-equal
// size, fixed by n and chunks alone, so a body that writes only its own
// piece gives the same bytes whatever the threads do. The calling thread
// runs chunk 0; an exception in any chunk is rethrown here (the first by
// chunk order) after every chunk has finished.
#include <algorithm>
#include <cstddef>
#include <exception>
#include <thread>
#include <vector>

namespace mp {

// Worker threads for a TileParams::threads value (0 = all cores), at least 1.
inline int tile_threads(int asked) {
  const int n = asked > 0 ? asked : static_cast<int>(std::thread::hardware_concurrency());
  return std::clamp(n, 1, 64);
}

// Start of chunk c of `chunks` over [0, n).
inline size_t chunk_begin(size_t n, int chunks, int c) {
  return n / static_cast<size_t>(chunks) * static_cast<size_t>(c) +
         std::min(n % static_cast<size_t>(chunks), static_cast<size_t>(c));
}

// body(chunk, begin, end) for each of `chunks` pieces of [0, n), in parallel.
template <class Body>
void parallel_chunks(size_t n, int chunks, Body&& body) {
  chunks = std::max(1, chunks);
  std::vector<std::exception_ptr> errors(static_cast<size_t>(chunks));
  auto run = [&](int c) {
    try {
      body(c, chunk_begin(n, chunks, c), chunk_begin(n, chunks, c + 1));
    } catch (...) {
      errors[static_cast<size_t>(c)] = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  for (int c = 1; c < chunks; ++c) pool.emplace_back(run, c);
  run(0);
  for (std::thread& t : pool) t.join();
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
}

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
