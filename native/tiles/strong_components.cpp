#include "tiles/strong_components.h"

#include <algorithm>

#include "common/error.h"

namespace mp {

std::vector<int> strong_components(const std::vector<std::int64_t>& offsets, const std::vector<int>& targets,
                                   int* component_count) {
  require(!offsets.empty(), "strong components: offsets must have node_count + 1 entries");
  const int n = static_cast<int>(offsets.size()) - 1;
  std::vector<int> index(n, -1), low(n, 0), component(n, -1), stack;
  std::vector<char> on_stack(n, 0);
  // Call stack of the depth-first search: node and position in its successor list.
  std::vector<std::pair<int, std::int64_t>> frames;
  int counter = 0, components = 0;
  for (int root = 0; root < n; ++root) {
    if (index[root] >= 0) continue;
    frames.push_back({root, offsets[root]});
    index[root] = low[root] = counter++;
    stack.push_back(root);
    on_stack[root] = 1;
    while (!frames.empty()) {
      auto& [v, pos] = frames.back();
      if (pos < offsets[v + 1]) {
        const int w = targets[pos++];
        require(w >= 0 && w < n, "strong components: edge target out of range");
        if (index[w] < 0) {
          index[w] = low[w] = counter++;
          stack.push_back(w);
          on_stack[w] = 1;
          frames.push_back({w, offsets[w]});  // invalidates v/pos; loop re-reads
        } else if (on_stack[w]) {
          low[v] = std::min(low[v], index[w]);
        }
        continue;
      }
      const int done = v;
      frames.pop_back();
      if (low[done] == index[done]) {
        int w;
        do {
          w = stack.back();
          stack.pop_back();
          on_stack[w] = 0;
          component[w] = components;
        } while (w != done);
        ++components;
      }
      if (!frames.empty()) {
        const int parent = frames.back().first;
        low[parent] = std::min(low[parent], low[done]);
      }
    }
  }
  if (component_count) *component_count = components;
  return component;
}

}  // namespace mp
