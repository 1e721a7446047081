#pragma once
// The phases connect_prop (connect.h) is split into, and what they share:
// the floor (cell geometry, open-side masks, the connections each cell may
// play, the tile indexes from the caller's ConnectCache) and the prop placed
// in the world (solids, boxes, outer portals). Internal to the props room:
// connect.h is its door.
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "library/layout.h"
#include "library/patch.h"
#include "library/prop_links.h"
#include "props/connect.h"
#include "props/connect_cache.h"
#include "props/connect_clearance.h"
#include "props/connect_index.h"
#include "props/pose_distance.h"
#include "props/reach_classes.h"

namespace mp::props {

// A part's patch frame in the world: p -> (x, y) + R(yaw) p.
struct Frame2 {
  double x = 0, y = 0, c = 1, s = 0, yaw = 0;
  void to_world(double u, double v, double& X, double& Y) const {
    X = x + c * u - s * v;
    Y = y + s * u + c * v;
  }
  void to_local(double X, double Y, double& u, double& v) const {
    const double dx = X - x, dy = Y - y;
    u = c * dx + s * dy;
    v = -s * dx + c * dy;
  }
};

// One solid box's footprint in the world, grown by the clearance when tested.
struct PlacedSolid {
  Frame2 frame;
  double x0, y0, x1, y1;  // patch frame [m]
  // World axis-aligned bounds grown by g.
  void bounds(double g, double& lx, double& ly, double& hx, double& hy) const;
  // Squared horizontal distance of a world point to the footprint [m^2].
  double distance2(double X, double Y) const;
};

// A patch portal on an outer face, in the world.
struct WorldPortal {
  int part = -1, index = -1;
  double x = 0, y = 0, heading = 0;
  int pose_frame = -1;
};

// The prop's parts placed in the world.
struct PlacedProp {
  std::vector<PlacedSolid> solids;  // one per box of every part's solid_boxes()
  std::vector<PlacedBox> boxes;     // the same boxes in 3D, for the joints
  std::vector<WorldPortal> entries, exits;  // on faces that meet the floor
};

// The layout's floor as connect_prop reads it.
class Floor {
 public:
  Floor(const Library& lib, const Layout& layout, ConnectCache& cache);
  const Library& lib() const { return *lib_; }
  const Layout& layout() const { return *layout_; }
  double cell_size() const { return size_; }
  bool present(int c) const;
  // The cell holding world point (X, Y), -1 outside the grid.
  int cell_at(double X, double Y) const;
  int mask(int c) const { return masks_[static_cast<size_t>(c)]; }
  double cell_x(int c) const { return layout_->origin_x + (c % layout_->width) * size_; }
  double cell_y(int c) const { return layout_->origin_y + (c / layout_->width) * size_; }
  const Patch& tile(int c) const;
  // The index of the tile of cell c (looked up once per call per tile).
  const TileIndex& index(int c);
  // The reach classes of that index for `heights` (a ConnectCache's), likewise.
  ReachClasses& reach_classes(int c, const std::shared_ptr<const JointsAtHeights>& heights);
  // Per connection of cell c's tile: may it play there (World's rule)?
  const std::vector<char>& usable(int c);
  // Column and row range of the cells within g of the rectangle [lx, hx] x [ly, hy].
  void cells_near(double lx, double ly, double hx, double hy, double g, int& i0, int& i1, int& j0, int& j1) const;

 private:
  const Library* lib_;
  const Layout* layout_;
  ConnectCache* cache_;
  double size_ = 0;
  std::vector<int> masks_;
  std::map<int, std::shared_ptr<const TileIndex>> indexes_;
  std::map<int, std::shared_ptr<ReachClasses>> reach_;  // for the heights of this call
  std::map<std::pair<int, int>, std::vector<char>> usable_;
};

// The parts of `links.parts` in the world; throws mp::Error naming `who`
// when a part's centre is off the floor.
PlacedProp place_in_world(const Floor& floor, const std::vector<PlacedPart>& parts, bool row, const std::string& who);

// Phase 1: the floor tile connections the prop blocks (pelvis path within
// `clearance` of a footprint, or a joint within `joint_clearance` of a box),
// appended to out.blocked_cell / blocked_conn sorted by cell. `heights`:
// joints_at_heights(body) (a ConnectCache's).
void block_tile_connections(Floor& floor, const PlacedProp& prop, const JointClearance& body,
                            const std::shared_ptr<const JointsAtHeights>& heights, const ConnectParams& params,
                            PropLinks& out);

// Phase 2: bridges into and out of the prop, widening each direction's
// thresholds within the stated bounds until one is found; fills out.bridges
// and out.report (explained in words).
void find_bridges(Floor& floor, const PlacedProp& prop, const JointClearance& body, const FramePositions& table,
                  const ConnectParams& params, const std::string& who, PropLinks& out);

}  // namespace mp::props
