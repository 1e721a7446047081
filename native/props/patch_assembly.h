#pragma once
// Turning found portals and connections (source frames, box frame) into
// library Patches and one LibraryMotion holding every frame they play.
#include <vector>

#include "library/patch.h"
#include "motion/database.h"
#include "props/prop_box.h"
#include "tiles/connection_search.h"
#include "tiles/ground_path.h"

namespace mp::props {

struct PortalSpec {
  int face = -1;             // side face 0..3
  double x = 0, y = 0;       // box frame [m]
  double heading = 0;        // [rad]
  int frame = -1;            // source frame of the pose
  int partner = -1;          // exits: entry it leads into (extensible parts)
};

// A connection as played source runs plus a linear edit that is full at the
// start (start_*, fading to 0 at the end, used to bend a merged entry onto
// its kept portal) and one that is full at the end (end_*, as the tile
// builder's edit).
struct ConnSpec {
  int entry = -1, exit = -1;
  std::vector<PlacedRun> runs;
  double start_dx = 0, start_dy = 0, start_dyaw = 0;
  double end_dx = 0, end_dy = 0, end_dyaw = 0;
};

// Source frames [first, end) of a take placed rigidly from the take's ground
// frame into `box`'s frame (theta = -yaw, the box centre at (sx/2, sy/2)).
PlacedRun box_frame_run(const PropBox& box, int first, int end);

// Root arc length of the placed runs [m].
double placed_length(const ConnSpec& c, const GroundPath& path);

// Samples of `c` (source frames) appended to `out`.
void append_samples(const ConnSpec& c, const GroundPath& path, std::vector<RootSample>& out);

// A patch with source frames in samples and pose_frame (remapped by
// assemble_library).
Patch make_patch(const std::string& name, PatchKind kind, const std::string& motion_type, double sx, double sy,
                 double sz, const std::vector<PortalSpec>& entries, const std::vector<PortalSpec>& exits,
                 const std::vector<ConnSpec>& connections, const GroundPath& path);

// One Library for `patches` (source frames inside): the union of the frames
// they use, in source order, as LibraryMotion (tiles/library_motion.h),
// every frame index remapped, each frame lowered by its take's prop floor
// (`take_floor`, per Database take [m]: the bottom of the take's prop box,
// prop_floors in prop_patch.h), so the patch plays with its box's bottom on
// the floor the solids stand on (z = 0 of the patch frame).
Library assemble_library(const Database& db, const GroundPath& path, std::vector<Patch> patches,
                         const std::vector<double>& take_floor);

}  // namespace mp::props
