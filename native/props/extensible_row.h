#pragma once
// One-direction extensible patches (docs/technique.md): a row of equal obstacles
// (hurdles) at a fixed spacing, built from takes that cross one obstacle
// (SFU hop / jump). Stairs would use the same code once such capture exists.
//
// Geometry: the row runs along the obstacle box's X axis (its yaw); one
// period is a cell of `spacing` x `width` centred on an obstacle. Faces:
// 3 (west, x = 0) and 1 (east, x = spacing) join neighbouring cells.
// Direction + travels west -> east, direction - east -> west.
//
// Middle (a 3D tile with two faces, the tile algorithm along one axis):
//   * exits: where the through crossings (entering one end face, leaving
//     the other) leave the cell;
//   * entries: the partner of every exit, at the same boundary point on the
//     opposite face with the exit's pose (the neighbouring cell's entry);
//   * connections from each partner entry: runs of a through crossing that
//     start at a frame similar to the entry's pose, are placed rigidly at
//     the entry and bent by the tile builder's linear edit onto an exit of
//     the same direction, with the pelvis over the obstacle centre while
//     crossing (these play the role of the paper's transition segments);
//   * pruning per direction: largest strongly connected component of the
//     entry/exit graph (tiles/pruning.h, no omni rule).
// Ends: the same cell with one face opening onto the floor: the lower end
// (outer face west) adds the captured + crossings from their own entries,
// the upper end (outer face east) the captured - crossings. All three share
// one portal numbering, so exit i's partner is entry partner[i] in the next
// part whichever part that is; end + middle x k + end is dead-end free for
// every k >= 0 (check_row verifies it).
#include <string>
#include <vector>

#include "library/patch.h"
#include "motion/database.h"
#include "props/prop_params.h"
#include "props/prop_patch.h"

namespace mp::props {

struct RowBuildReport {
  int through[2] = {0, 0};          // captured crossings per direction (+, -)
  int searched_starts = 0;          // start frames tried for partner entries
  int found_connections = 0;        // partner-entry connections before pruning
  int pruned_pairs[2] = {0, 0};     // exit/partner pairs removed per direction
  double period_measured = 0;       // spacing from the data, 0 when only one obstacle per take [m]
  std::vector<RemovedSegment> removed;
  FootReport feet;                  // every connection of the three parts
  std::string json;
};

struct RowBuild {
  Library library;  // patches: 0 lower end, 1 middle, 2 upper end
  RowBuildReport report;
};

// `sources`: each take with the box of the obstacle it crosses (box yaw =
// row axis). Throws mp::Error when no take crosses the row, or nothing
// survives pruning in either direction.
RowBuild build_extensible_row(const Database& db, const std::vector<PropSource>& sources, const RowParams& params);

struct RowCheck {
  bool dead_end_free = false;   // every portal of the chain lies on a floor -> floor path both ways
  bool crosses_forward = false, crosses_backward = false;
  int nodes = 0, edges = 0;
  std::string problem;          // first problem found, empty when fine
};

// The chain lower end + middle x k + upper end as a graph (portals of every
// part, connections, exit -> partner entry of the neighbouring part, outer
// exits -> floor -> outer entries): checks that every portal lies on a
// floor-to-floor path and that the row is crossed both ways.
RowCheck check_row(const Library& row, int k);

}  // namespace mp::props
