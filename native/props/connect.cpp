#include "props/connect.h"

#include <cmath>
#include <string>

#include "common/error.h"
#include "props/connect_cache.h"
#include "props/connect_clearance.h"
#include "props/connect_floor.h"

namespace mp::props {

namespace {

std::string prop_name(const PropInstance& inst) {
  return "prop '" + (inst.name.empty() ? std::string("(unnamed)") : inst.name) + "'";
}

}  // namespace

void validate_connect_params(const ConnectParams& p) {
  auto nonneg = [](double v) { return std::isfinite(v) && v >= 0; };
  require(nonneg(p.max_position_edit) && nonneg(p.position_edit_per_metre) && nonneg(p.max_heading_edit) &&
              nonneg(p.heading_edit_per_metre),
          "connect: edit tolerances must be finite and >= 0");
  require(std::isfinite(p.pose_threshold) && p.pose_threshold > 0, "connect: pose_threshold must be > 0");
  require(nonneg(p.clearance), "connect: clearance must be finite and >= 0");
  require(nonneg(p.min_length), "connect: min_length must be finite and >= 0");
  require(nonneg(p.joint_clearance), "connect: joint_clearance must be finite and >= 0");
  require(p.widen_steps >= 0 && p.widen_steps <= 100, "connect: widen_steps must be in [0, 100], got " +
                                                           std::to_string(p.widen_steps));
  require(std::isfinite(p.widen_pose_factor) && p.widen_pose_factor >= 1 && std::isfinite(p.widen_edit_factor) &&
              p.widen_edit_factor >= 1,
          "connect: widen_pose_factor and widen_edit_factor must be finite and >= 1");
  require(p.max_bridges_per_portal >= 0, "connect: max_bridges_per_portal must be >= 0");
  require(p.threads >= 0, "connect: threads must be >= 0 (0 = every hardware thread)");
  require(p.motion_search_below >= 0, "connect: motion_search_below must be >= 0");
  require(p.motion_candidates >= 1 && p.motion_candidates <= 1000,
          "connect: motion_candidates must be in [1, 1000], got " + std::to_string(p.motion_candidates));
  require(std::isfinite(p.motion_search_length) && p.motion_search_length > 0 && p.motion_search_length <= 100,
          "connect: motion_search_length must be in (0, 100] m");
}

std::vector<PlacedPart> place_parts(const Library& lib, const PropInstance& inst) {
  const std::string who = prop_name(inst);
  const int n = static_cast<int>(lib.patches.size());
  require(inst.patch >= 0 && inst.patch < n,
          who + ": patch index " + std::to_string(inst.patch) + " is not in the library (it has " + std::to_string(n) +
              " patches)");
  require(std::isfinite(inst.x) && std::isfinite(inst.y) && std::isfinite(inst.yaw),
          who + ": position and yaw must be finite");
  require(inst.periods >= 0, who + ": periods must be >= 0, got " + std::to_string(inst.periods));
  require(inst.capacity >= 0, who + ": capacity must be >= 0 (0 = unlimited), got " + std::to_string(inst.capacity));
  require(std::isfinite(inst.use_probability) && inst.use_probability >= 0 && inst.use_probability <= 1,
          who + ": use_probability must be in [0, 1]");
  const Patch& first = lib.patches[static_cast<size_t>(inst.patch)];
  const std::string pname = "patch " + std::to_string(inst.patch) + " '" + first.name + "'";
  std::vector<int> patches;
  if (first.kind == PatchKind::Prop) {
    require(inst.periods == 0, who + ": " + pname + " is a single prop, not a row: periods must be 0, got " +
                                   std::to_string(inst.periods));
    patches.push_back(inst.patch);
  } else if (first.kind == PatchKind::ExtensibleEnd) {
    const bool row = inst.patch + 2 < n && lib.patches[static_cast<size_t>(inst.patch) + 1].kind == PatchKind::ExtensibleMiddle &&
                     lib.patches[static_cast<size_t>(inst.patch) + 2].kind == PatchKind::ExtensibleEnd;
    if (!row) {
      const bool upper = inst.patch >= 2 && lib.patches[static_cast<size_t>(inst.patch) - 1].kind == PatchKind::ExtensibleMiddle;
      fail(who + ": " + pname +
           (upper ? " is the upper end of a row: place the row by its lower end (patch " +
                        std::to_string(inst.patch - 2) + ")"
                  : " is a row end but is not followed by the row's middle and upper end in the library"));
    }
    patches.push_back(inst.patch);
    for (int i = 0; i < inst.periods; ++i) patches.push_back(inst.patch + 1);
    patches.push_back(inst.patch + 2);
  } else {
    fail(who + ": " + pname + " is a " +
         (first.kind == PatchKind::Tile ? std::string("floor tile")
                                        : first.kind == PatchKind::ExtensibleMiddle ? std::string("row middle")
                                                                                    : std::string("transition")) +
         ", not a prop patch or a row's lower end");
  }
  require(lib.motion.skeleton.size() > 0 && lib.motion.frame_count() > 0,
          who + ": the library has no motion (skeleton and frames) to measure poses with");
  const int F = lib.motion.frame_count();
  for (int pi : {patches.front(), patches.size() > 1 ? patches[1] : patches.front(), patches.back()}) {
    const Patch& p = lib.patches[static_cast<size_t>(pi)];
    require(p.size_x > 0 && p.size_y > 0, who + ": patch '" + p.name + "' has no size");
    for (const auto* list : {&p.entries, &p.exits})
      for (const Portal& q : *list)
        require(q.pose_frame >= 0 && q.pose_frame < F,
                who + ": patch '" + p.name + "' has a portal pose frame " + std::to_string(q.pose_frame) +
                    " outside the library motion's " + std::to_string(F) +
                    " frames (a patch built for another skeleton or library: merge it into this library first)");
  }
  const double c = std::cos(inst.yaw), s = std::sin(inst.yaw);
  std::vector<PlacedPart> parts;
  double along = 0;
  for (size_t i = 0; i < patches.size(); ++i) {
    const Patch& p = lib.patches[static_cast<size_t>(patches[i])];
    // Centre of this part, then its min corner.
    const double cx = inst.x + along * c, cy = inst.y + along * s;
    const double hx = 0.5 * p.size_x, hy = 0.5 * p.size_y;
    PlacedPart part;
    part.patch = patches[i];
    part.x = cx - (c * hx - s * hy);
    part.y = cy - (s * hx + c * hy);
    part.yaw = inst.yaw;
    parts.push_back(part);
    if (i + 1 < patches.size()) along += 0.5 * p.size_x + 0.5 * lib.patches[static_cast<size_t>(patches[i + 1])].size_x;
  }
  return parts;
}

std::vector<int> cell_masks(const Layout& l) {
  const int n = static_cast<int>(l.cells.size());
  std::vector<int> m(static_cast<size_t>(n), 0);
  for (int c = 0; c < n; ++c) {
    if (l.cells[static_cast<size_t>(c)].type == CellType::Empty) continue;
    for (int s = 0; s < 4; ++s) {
      const int nb = l.neighbour(c, static_cast<Side>(s));
      if (nb >= 0 && l.cells[static_cast<size_t>(nb)].type != CellType::Empty &&
          l.cells[static_cast<size_t>(nb)].patch == l.cells[static_cast<size_t>(c)].patch)
        m[static_cast<size_t>(c)] |= 1 << s;
    }
  }
  return m;
}

PropLinks connect_prop(const Library& lib, const Layout& layout, const PropInstance& inst, const ConnectParams& params,
                       ConnectCache& cache) {
  validate_connect_params(params);
  layout.validate(lib);
  const std::string who = prop_name(inst);
  PropLinks out;
  out.parts = place_parts(lib, inst);
  Floor floor(lib, layout, cache);
  const bool row = lib.patches[static_cast<size_t>(inst.patch)].kind == PatchKind::ExtensibleEnd;
  const PlacedProp prop = place_in_world(floor, out.parts, row, who);
  const std::shared_ptr<const FramePositions> table = cache.frame_positions(lib.motion);
  const JointClearance body(table, prop.boxes, params.joint_clearance);
  block_tile_connections(floor, prop, body, cache.joints_at_heights(body), params, out);
  find_bridges(floor, prop, body, *table, params, who, out);
  return out;
}

PropLinks connect_prop(const Library& lib, const Layout& layout, const PropInstance& inst,
                       const ConnectParams& params) {
  ConnectCache cache;
  return connect_prop(lib, layout, inst, params, cache);
}

}  // namespace mp::props
