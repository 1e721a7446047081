#pragma once
// Parameters of the square-tile builder (docs/technique.md, "Square tiles").
// Every tunable has its unit and its limits; build_tile() checks them.
#include <cstdint>
#include <string>

namespace mp {

struct TileParams {
  // --- the tile -----------------------------------------------------------
  double size = 1.6;               // side of the square tile [m] [> 0]
  std::string name = "walk";       // Patch::name
  std::string motion_type = "walk";  // Patch::motion_type
  double fps = 30.0;               // library frame rate; the database is resampled to it [fps] [> 0]

  // --- entries and exits --------------------------------------------------
  // Extra grid placements: the grid is laid `grid_offsets` times over every
  // take, shifted diagonally by k/grid_offsets of the tile size (k = 0..n-1),
  // so one path yields more (different) crossings. [1 .. 8]
  // Measured on Bandai normal walk + turns (17k frames, 1.6 m): 1 offset
  // keeps 328 entries, 2 offsets 1588 (the default).
  int grid_offsets = 2;
  // Copy every entry, exit and connection rotated by 90, 180 and 270 degrees.
  // Without it the Bandai tile prunes to nothing (walks mostly run one way).
  bool symmetry = true;
  // Ignore crossings within this distance of a tile corner: there the side is
  // ambiguous and a connection would leave through the neighbouring side at
  // once. [m] [>= 0, < size / 2]
  double corner_margin = 0.05;

  // --- connecting motions -------------------------------------------------
  // Linear editing model: at the end of a run of arc length L the root may be
  // moved by at most min(max_position_edit, position_edit_per_metre * L) and
  // turned by at most min(max_heading_edit, heading_edit_per_metre * L);
  // the edit grows linearly (in arc length) from 0 at the entry.
  double max_position_edit = 0.15;      // [m] [>= 0]
  double position_edit_per_metre = 0.1; // [m / m] [>= 0]
  double max_heading_edit = 0.35;       // [rad] [>= 0]  (~20 degrees)
  double heading_edit_per_metre = 0.25; // [rad / m] [>= 0]
  // Shortest and longest connection (root arc length, played time).
  double min_length = 0.4;       // [m] [>= 0]
  double max_duration = 6.0;     // [s] [> 0]
  // Edited root samples may stray outside the tile by at most this (the
  // entry itself lies on the boundary, so the first steps graze it). [m] [>= 0]
  double inside_tolerance = 0.02;
  // Jumps (motion-graph transitions at similar frames): a run may jump from
  // frame k to a frame similar to k and play on from there, at most
  // max_jumps times. Jumps are tried only within jump_window frames of the
  // end of a take (so short takes still connect) and to at most jump_fanout
  // of the similar frames (nearest first), to bound the search. [>= 0]
  int max_jumps = 1;
  int jump_window = 2;         // [frames] [>= 1]
  int jump_fanout = 6;         // [>= 1]
  // Start frames and jump targets only at local minima of the distance
  // along each similar stretch of a take (the closest frame of a run of
  // consecutive similar frames); false = every similar frame.
  bool local_minima_only = true;
  // Keep at most this many start frames per entry (the entry's own frame
  // first, then similar frames nearest first). 0 = all. [>= 0]
  int max_starts = 0;
  // After pruning, per entry keep at most this many connections to each
  // side, the cheapest edits first, and prune again (0 = keep all). Bounds
  // the file: every connection stores one root sample per played frame
  // (uncapped, the Bandai normal tile holds 626k connections, 570 MB). [>= 0]
  int max_connections_per_side = 8;
  // Worker threads for the connection search; 0 = hardware concurrency.
  int threads = 0;

  // --- pruning ------------------------------------------------------------
  bool require_omni = true;        // rule (a) of pruning: every entry needs its ways out (see `family`)
  // Which ways out rule (a) asks of an entry: "omni" (all four sides),
  // "lanes" (straight on and back: straight lanes along both axes, through
  // the rotated copies, with dead ends), "turns" (straight on, left and
  // right, no U-turn: every kind but dead ends), or "auto": omni, then turns
  // when the omni rule leaves nothing (data that never reverses within a
  // tile), then lanes (straight-only data, e.g. runs); when even the
  // lane rule leaves nothing, straight on only (straight lanes, which no
  // finite layout can use alone: build-tile then fails in words).
  std::string family = "auto";
  bool keep_largest_scc = true;    // keep the largest strongly connected component
};

}  // namespace mp
