#include "tiles/strong_components.h"

#include <algorithm>
#include <climits>

#include "common/error.h"

namespace mp {

namespace {

// A node's key: unvisited, its Tarjan index while it is on the stack, or
// done (its component is complete). One load per edge tells the three
// apart, and a done node's key leaves low unchanged under min, which is
// Tarjan's "only nodes on the stack lower low".
constexpr int kUnvisited = -1;
constexpr int kDone = INT_MAX;

}  // namespace

std::vector<int> strong_components(const std::vector<std::int64_t>& offsets, const std::vector<int>& targets,
                                   int* component_count) {
  require(!offsets.empty(), "strong components: offsets must have node_count + 1 entries");
  const int n = static_cast<int>(offsets.size()) - 1;
  // Every edge is read once below; checking them first keeps the loop tight.
  require(std::all_of(targets.begin(), targets.end(), [n](int w) { return w >= 0 && w < n; }),
          "strong components: edge target out of range");
  std::vector<int> key(n, kUnvisited), low(n, 0), component(n, -1), stack;
  // Call stack of the depth-first search: node and position in its successor list.
  std::vector<std::pair<int, std::int64_t>> frames;
  int counter = 0, components = 0;
  auto visit = [&](int w) {
    key[w] = low[w] = counter++;
    stack.push_back(w);
    frames.push_back({w, offsets[w]});
  };
  for (int root = 0; root < n; ++root) {
    if (key[root] != kUnvisited) continue;
    visit(root);
    while (!frames.empty()) {
      // Scan v's successors up to the first unvisited one (most are visited
      // in the dense graphs pruning makes), keeping low in a register.
      const int v = frames.back().first;
      std::int64_t pos = frames.back().second;
      const std::int64_t end = offsets[v + 1];
      int low_v = low[v], next = kUnvisited;
      while (pos < end) {
        const int w = targets[pos++];
        const int k = key[w];
        if (k == kUnvisited) {
          next = w;
          break;
        }
        low_v = std::min(low_v, k);
      }
      low[v] = low_v;
      frames.back().second = pos;
      if (next != kUnvisited) {
        visit(next);  // invalidates frames.back(); the loop re-reads it
        continue;
      }
      frames.pop_back();
      if (low_v == key[v]) {
        int w;
        do {
          w = stack.back();
          stack.pop_back();
          key[w] = kDone;
          component[w] = components;
        } while (w != v);
        ++components;
      }
      if (!frames.empty()) {
        const int parent = frames.back().first;
        low[parent] = std::min(low[parent], low_v);
      }
    }
  }
  if (component_count) *component_count = components;
  return component;
}

}  // namespace mp
