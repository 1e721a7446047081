#pragma once
// The data that passes from the offline builder to the runtime: patches
// (square tiles, prop boxes, extensible parts) with their entries, exits and
// connections, and the compact motion that the connections play.
//
// Frames of reference (docs/conventions.md):
//   * Ground frame = Blender axes: Z up, metres, yaw = heading angle about +Z,
//     0 along +X, counter-clockwise positive, radians.
//   * A patch's local frame has its origin at the patch's minimum corner; a
//     tile covers [0, size] x [0, size] in X and Y.
//
// Owned by the build room (which fills it) and read by the runtime room
// (which never sees raw mocap). The file format lives in library_file.h.
#include <cstdint>
#include <string>
#include <vector>

#include "library/sample_recipe.h"
#include "motion/skeleton.h"

namespace mp {

enum class PatchKind : std::uint8_t {
  Tile = 0,              // square floor tile (omni or with some sides closed)
  Prop = 1,              // non-extensible 3D patch (seat, box, obstacle)
  ExtensibleEnd = 2,     // lower/upper end of an extensible patch
  ExtensibleMiddle = 3,  // repeatable middle part (a 3D tile with two faces)
  Transition = 4,        // joins two motion types or two patch parts
};

// Patches a layout cell may hold: floor tiles and transition tiles (square
// cells between two tile types, docs/tiles.md).
inline bool is_floor_patch(PatchKind k) { return k == PatchKind::Tile || k == PatchKind::Transition; }

// Sides of a square tile, counter-clockwise from the south side.
enum class Side : std::uint8_t {
  South = 0,  // y = 0, runs +X
  East = 1,   // x = size, runs +Y
  North = 2,  // y = size, runs -X
  West = 3,   // x = 0, runs -Y
  Face = 4,   // a face of a prop box (see Portal::face)
};

// The side a tile exit on `s` leads into on the neighbouring tile.
inline Side opposite(Side s) { return static_cast<Side>((static_cast<int>(s) + 2) % 4); }

// An entry or an exit: a point on the patch boundary, a heading and the pose
// the character has when it crosses there. Tiles (native/tiles, docs/tiles.md):
// `heading` is the pelvis heading at the crossing (a fixed pelvis body axis
// projected on the ground, see tiles/ground_path.h), not the velocity
// direction; exit i and its partner entry share position (seen from the
// neighbouring tile) and heading exactly.
struct Portal {
  Side side = Side::South;
  std::int32_t face = -1;      // prop box face index when side == Face
  float x = 0, y = 0;          // crossing point in the patch frame [m]
  float heading = 0;           // pelvis heading at the crossing [rad], in (-pi, pi]
  std::int32_t pose_frame = -1;  // LibraryMotion frame nearest the crossing
  std::int32_t partner = -1;   // tile exits: entry (on the opposite side) at the same boundary point; -1 none
};

// The edited pelvis ground pose of one played frame, in the patch frame.
struct RootSample {
  std::int32_t frame = -1;  // LibraryMotion frame played here
  float x = 0, y = 0;       // pelvis projected on the ground [m]
  float yaw = 0;            // pelvis heading [rad]
};

// One motion segment from an entry to an exit. Its samples cover the frames
// from the entry crossing up to, not including, the exit crossing: the next
// connection's first sample follows it directly. Wherever a sample's frame is
// not the previous sample's frame + 1 the motion jumps (inside a connection,
// or at the junction between two connections); the runtime smooths there.
struct Connection {
  std::int32_t entry = -1, exit = -1;
  std::int32_t first_sample = 0, sample_count = 0;  // range in Patch::samples
  std::int32_t jumps = 0;                           // discontinuities inside
  float edit_dx = 0, edit_dy = 0, edit_dyaw = 0;    // end-point edit applied [m, m, rad]
  // Tiles: bit m set = usable in a tile whose open_sides == m (so one omni
  // tile serves straight, corner, T and dead-end cells without copies).
  std::uint16_t valid_masks = 0xFFFF;
};

struct Patch {
  std::string name;
  PatchKind kind = PatchKind::Tile;
  std::string motion_type;             // "walk", "run", "sit", ...
  float size_x = 0, size_y = 0, size_z = 0;  // box extent [m]
  std::uint8_t open_sides = 0xF;       // tiles: bit s set = side s has entries/exits
  // Tiles: bit m set = the connections valid for open-side mask m leave every
  // entry on an open side at least one way out through an open side (no dead
  // ends). Bit 15 is the omni tile. Masks without the bit cannot be laid out.
  // Bit 0 (all sides closed) is never set by the tile builder.
  std::uint16_t complete_masks = 0;
  // Props and row parts: the prop's solid (the box the prop itself fills,
  // without the room around it that the patch box adds), in the patch frame
  // [m]: a pelvis path must keep out of it, so floor connections through it
  // are dropped when the prop is placed (props/connect.h). Zero size for
  // tiles (and for patches that have no solid). Library files before format
  // version 2 do not store it: library_file.cpp derives it on load.
  struct Solid {
    float min_x = 0, min_y = 0, min_z = 0;
    float max_x = 0, max_y = 0, max_z = 0;
    bool empty() const { return !(max_x > min_x && max_y > min_y); }
  };
  Solid solid;
  // The prop's solid as one or more boxes in the patch frame (a two-level
  // step is two boxes; the top of each is a support level feet may stand on).
  // `solid` is their bounding box. Empty: the one box `solid` (tiles, and
  // libraries written before solids were stored). Read through solid_boxes().
  std::vector<Solid> solids;
  std::vector<Portal> entries, exits;
  std::vector<Connection> connections;
  std::vector<RootSample> samples;
  // Optional (tile builder): how each connection's samples were made, one
  // recipe per connection, its runs in `recipe_runs`, over the library
  // motion's `ground` path. `samples` stays the data the runtime plays; the
  // file stores the recipes instead when they remake `samples` exactly
  // (library_file.cpp checks), and the reader remakes the samples from them.
  // Edits that change samples without the recipes only cost file size.
  std::vector<SampleRecipe> recipes;
  std::vector<SampleRun> recipe_runs;
};

// The boxes a patch's prop fills: `solids` when stored, else `solid` alone
// (nothing for tiles). Every check against the prop goes through this.
inline std::vector<Patch::Solid> solid_boxes(const Patch& p) {
  if (!p.solids.empty()) return p.solids;
  if (p.solid.empty()) return {};
  return {p.solid};
}

// The compact motion all patches play: only frames some connection uses,
// in a canonical form the runtime can place directly.
//   rotations: frames x joints x 4 (w, x, y, z). Joints other than the root
//     are local, parent-relative, in the skeleton's own frames. Joint 0 holds
//     the root's orientation relative to the pelvis ground frame (pelvis
//     projected on the ground, heading turned to yaw 0), in Blender axes.
//   root_offsets: frames x 3, the root joint's position in that same pelvis
//     ground frame [m] (so z is the height above the floor).
// Joints other than the root use the skeleton's rest offsets as their
// translations (per-frame position channels are folded into root_offsets).
struct LibraryMotion {
  Skeleton skeleton;          // metres
  double fps = 30.0;
  std::vector<float> rotations;
  std::vector<float> root_offsets;
  std::vector<std::string> sources;  // source takes the frames came from
  // Optional: frames x 3 (x, y, yaw) [m, m, rad], each frame's pelvis ground
  // pose in its source take, as the tile builder placed it (Patch::recipes
  // place this path). Empty when no patch has recipes.
  std::vector<double> ground;
  int frame_count() const {
    return skeleton.size() ? static_cast<int>(rotations.size() / (4 * static_cast<size_t>(skeleton.size()))) : 0;
  }
};

struct Library {
  LibraryMotion motion;
  std::vector<Patch> patches;
  std::string build_info;  // free text: parameters and statistics of the build (JSON)
};

}  // namespace mp
