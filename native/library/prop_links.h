#pragma once
// Props placed on the tiled floor, and how each one is joined to the tiles
// (docs/technique.md step 6, docs/props.md). The hand-over
// between the props room, which finds the joining motions
// (props::connect_prop, native/props/connect.h), and the runtime, which plays
// them (World, Crowd). Frames: world = Blender ground frame, metres, radians.
//
// The graph a character walks, with props:
//   tile state (cell, entry) --tile connection--> tile state (next cell, partner entry)
//   tile state (cell, entry) --bridge in-->       prop entry (part, entry)
//   prop entry (part, entry) --patch connection--> prop exit (part, exit)
//   prop exit (part, exit)    --inner face-->      prop entry (next part, partner)  [rows]
//   prop exit (part, exit)    --bridge out-->      tile state (cell m's connection k ends; World::next_*)
// Bridges are cut from the floor tile's own connections (they start at a
// tile entry, or end at a tile exit), bent by the linear edit onto the patch
// portal, so their poses are tile poses at the tile end and similar to the
// patch portal's pose at the other; a bridge through the library's motion
// joins such a cut to a placed piece of other library motion (Bridge::jump).
#include <cstdint>
#include <string>
#include <vector>

#include "library/patch.h"

namespace mp {

// One prop on the floor. (x, y) is the centre of the first part's patch box
// on the ground (= the prop's centre: patch boxes are the prop box grown
// evenly), yaw the direction of the patch's +X axis.
struct PropInstance {
  std::string name;              // for messages and stats (the Blender object's name)
  std::int32_t patch = -1;       // Library::patches index: a Prop patch, or a row's lower end
  double x = 0, y = 0, yaw = 0;  // [m, m, rad]
  std::int32_t periods = 0;      // rows: middle parts between the two ends [>= 0]
  // Behaviour. capacity: characters inside the prop (bridge in .. bridge
  // out) at once, 0 = unlimited (a row of hurdles); a seat holds 1.
  std::int32_t capacity = 1;
  double use_probability = 0.5;  // [0, 1] chance to take a free prop when a bridge starts at the character's entry
};

// A patch (or one part of a row) as placed in the world: patch frame point
// p -> world (x, y) + R(yaw) p.
struct PlacedPart {
  std::int32_t patch = -1;
  double x = 0, y = 0, yaw = 0;  // world pose of the patch frame origin (its min corner) [m, m, rad]
};

struct Bridge {
  bool into_patch = true;
  // into_patch: starts at tile state (cell, tile_entry) and ends at entry
  //   `portal` of part `part`; cut from the start of connection tile_conn.
  // out of the patch: starts at exit `portal` of part `part` and ends where
  //   connection tile_conn of cell's tile ends (the next state is
  //   World::next_cell(cell, tile_conn), next_entry(...)); cut from its end.
  std::int32_t cell = -1, tile_conn = -1, tile_entry = -1;
  std::int32_t part = -1, portal = -1;
  // Played frames in the world frame, from the start crossing up to, not
  // including, the end crossing (as Patch::samples).
  std::vector<RootSample> samples;
  float edit_dx = 0, edit_dy = 0, edit_dyaw = 0;  // edit at the patch end [m, m, rad]
  float pose_distance = 0;                        // pose distance at the patch portal (similarity.h units)
  // A bridge through the library's motion (props/connect.h motion search)
  // has two pieces, joined at sample `jump` (-1: one cut, no jump):
  //   into_patch: samples [0, jump) are tile_conn's prefix (edited as above,
  //     the edit full at the jump), samples [jump, end) are the tile samples
  //     [via_first, via_first + end - jump) of connection via_conn of cell
  //     via_cell's tile, moved rigidly so the sample after them lands on the portal;
  //   out: samples [0, jump) are the tile samples [via_first, via_first +
  //     jump) of via_conn moved rigidly so the first lies on the portal,
  //     samples [jump, end) tile_conn's suffix (edit full at the jump).
  // edit_* is then the edit at the jump, jump_pose_distance the pose
  // distance between the frames either side of it.
  std::int32_t jump = -1;
  std::int32_t via_cell = -1, via_conn = -1, via_first = -1;
  float jump_pose_distance = 0;
};

// How the bridges of one prop were found, or why none were (connect.h).
struct PortalReport {
  bool into_patch = true;
  std::int32_t part = -1, portal = -1;
  float x = 0, y = 0;                   // world position of the portal [m]
  std::int32_t near_samples = 0;        // floor samples within the edit tolerance (position, heading, length)
  float closest_pose = -1;              // smallest pose distance among them (-1: none near)
  std::int32_t pose_matches = 0;        // ... below the pose threshold used
  std::int32_t through_solid = 0;       // pose matches whose bridge would bring a joint into a solid
  std::int32_t bridges = 0;             // bridges kept
  std::int32_t motion_bridges = 0;      // ... of them through the library's motion (Bridge::jump >= 0)
};
struct ConnectReport {
  // Per direction (0 into the patch, 1 out of it): the thresholds the search
  // ended with, and how many widening steps it took (0 = the given ones).
  float pose_threshold[2] = {0, 0}, max_position_edit[2] = {0, 0}, max_heading_edit[2] = {0, 0};
  std::int32_t widen_steps[2] = {0, 0};
  std::vector<PortalReport> portals;  // every outer portal, entries then exits, at the last thresholds tried
  std::string problem;                // empty when bridges lead in and out; else why not, in words
  std::string advice;                 // what would help, when problem is set
};

struct PropLinks {
  std::vector<PlacedPart> parts;  // a Prop patch: 1; a row: lower end, middle x periods, upper end
  std::vector<Bridge> bridges;
  // Tile connections that pass through the prop's solid: the runtime drops
  // them (pairs: cell index, connection index in that cell's tile).
  std::vector<std::int32_t> blocked_cell, blocked_conn;
  ConnectReport report;  // diagnostics of the search (hand-made links may leave it empty)
};

}  // namespace mp
