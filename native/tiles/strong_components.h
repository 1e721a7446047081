#pragma once
// Strongly connected components (Tarjan 1972), iterative so that graphs of
// any depth never overflow the call stack.
#include <cstdint>
#include <vector>

namespace mp {

// Graph in CSR form: the successors of node v are targets[offsets[v] .. offsets[v+1]).
// Returns the component id of every node (ids 0 .. count-1, in Tarjan's
// completion order, i.e. reverse topological order of the condensation).
std::vector<int> strong_components(const std::vector<std::int64_t>& offsets, const std::vector<int>& targets,
                                   int* component_count = nullptr);

}  // namespace mp
