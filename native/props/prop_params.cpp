#include "props/prop_params.h"

#include <cmath>

#include "common/error.h"
#include "tiles/build_tile.h"

namespace mp::props {

void validate_prop_params(const PropParams& p) {
  require(!p.name.empty(), "prop params: name must not be empty");
  require(std::isfinite(p.margin) && p.margin >= 0 && p.margin <= 5, "prop params: margin must be in [0, 5] m");
  require(p.min_inside_frames >= 1, "prop params: min_inside_frames must be >= 1");
  require(std::isfinite(p.merge_distance) && p.merge_distance >= 0, "prop params: merge_distance must be >= 0 m");
  require(std::isfinite(p.merge_heading) && p.merge_heading >= 0, "prop params: merge_heading must be >= 0 rad");
  require(std::isfinite(p.merge_pose) && p.merge_pose >= 0, "prop params: merge_pose must be >= 0");
  require(std::isfinite(p.contact_band) && p.contact_band > 0, "prop params: contact_band must be > 0 m");
  require(std::isfinite(p.footprint_margin) && p.footprint_margin >= 0,
          "prop params: footprint_margin must be >= 0 m");
}

void validate_row_params(const RowParams& p) {
  validate_prop_params(p.prop);
  require(std::isfinite(p.spacing) && p.spacing > 0 && p.spacing <= 20, "row params: spacing must be in (0, 20] m");
  require(std::isfinite(p.width) && p.width > 0 && p.width <= 20, "row params: width must be in (0, 20] m");
  require(std::isfinite(p.pose_threshold) && p.pose_threshold > 0, "row params: pose_threshold must be > 0");
  require(std::isfinite(p.over_tolerance) && p.over_tolerance > 0, "row params: over_tolerance must be > 0 m");
  require(std::isfinite(p.jump_threshold) && p.jump_threshold > 0, "row params: jump_threshold must be > 0");
  require(p.start_window >= 0, "row params: start_window must be >= 0 frames");
  TileParams t = p.edit;
  t.size = p.spacing;  // only the edit tolerances are used
  validate_tile_params(t);
}

}  // namespace mp::props
