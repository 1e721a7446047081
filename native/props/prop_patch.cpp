#include "props/prop_patch.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "common/error.h"
#include "props/patch_assembly.h"
#include "similarity/similarity.h"
#include "tiles/ground_path.h"
#include "tiles/json_text.h"

namespace mp::props {

namespace {

// Closest approach of a take's path to the box footprint, for the error
// message of a box that is never crossed.
std::string closest_approach(const Database& db, const GroundPath& path, const PropSource& s) {
  const Take& t = db.takes[s.take];
  double best = std::numeric_limits<double>::infinity();
  int at = t.first_frame;
  for (int f = t.first_frame; f < t.first_frame + t.frame_count; ++f) {
    const Ground2 b = to_box(s.box, path.x[f], path.y[f]);
    const double dx = std::max({-b.x, b.x - s.box.sx, 0.0}), dy = std::max({-b.y, b.y - s.box.sy, 0.0});
    const double d = std::hypot(dx, dy);
    if (d < best) {
      best = d;
      at = f;
    }
  }
  char buf[160];
  if (best == 0.0)
    std::snprintf(buf, sizeof buf, "the pelvis stays inside the box for the whole take");
  else
    std::snprintf(buf, sizeof buf, "the pelvis path comes no closer than %.2f m (frame %d)", best,
                  at - t.first_frame);
  return buf;
}

struct Found {
  Segment seg;
  PropSource src;
};

// Greedy merge of portals: each joins the first kept portal it is similar
// to, else becomes a kept one. Returns kept index per portal.
std::vector<int> merge_portals(const Database& db, const std::vector<PortalSpec>& portals, const PropParams& p,
                               std::vector<int>& kept) {
  std::vector<int> into(portals.size(), -1);
  const bool on = p.merge_distance > 0 && p.merge_heading > 0 && p.merge_pose > 0;
  for (size_t i = 0; i < portals.size(); ++i) {
    const PortalSpec& a = portals[i];
    if (on)
      for (int k : kept) {
        const PortalSpec& b = portals[k];
        if (a.face != b.face) continue;
        if (std::hypot(a.x - b.x, a.y - b.y) >= p.merge_distance) continue;
        if (std::abs(mp::wrap_angle(a.heading - b.heading)) >= p.merge_heading) continue;
        if (frame_distance(db, a.frame, b.frame, p.similarity) >= p.merge_pose) continue;
        into[i] = k;
        break;
      }
    if (into[i] < 0) {
      into[i] = static_cast<int>(i);
      kept.push_back(static_cast<int>(i));
    }
  }
  return into;
}

// The prop, centred in the patch box: `solid` is the box (or the bounding
// box of the given solids), `solids` the given solids moved into the patch frame.
void set_solids(Patch& patch, const PropSource& src, double margin) {
  const auto m = static_cast<float>(margin);
  const PropBox& b = src.box;
  patch.solid = {m, m, 0.0f, m + static_cast<float>(b.sx), m + static_cast<float>(b.sy), static_cast<float>(b.sz)};
  if (src.solids.empty()) return;
  Patch::Solid all{1e30f, 1e30f, 1e30f, -1e30f, -1e30f, -1e30f};
  for (Patch::Solid s : src.solids) {
    s.min_x += m, s.max_x += m, s.min_y += m, s.max_y += m;
    patch.solids.push_back(s);
    all = {std::min(all.min_x, s.min_x), std::min(all.min_y, s.min_y), std::min(all.min_z, s.min_z),
           std::max(all.max_x, s.max_x), std::max(all.max_y, s.max_y), std::max(all.max_z, s.max_z)};
  }
  patch.solid = all;
}

bool same_solids(const std::vector<Patch::Solid>& a, const std::vector<Patch::Solid>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    for (auto m : {&Patch::Solid::min_x, &Patch::Solid::min_y, &Patch::Solid::min_z, &Patch::Solid::max_x,
                   &Patch::Solid::max_y, &Patch::Solid::max_z})
      if (std::abs(a[i].*m - b[i].*m) > 0.01f) return false;
  return true;
}

std::string solids_json(const Patch& p) {
  std::string out = "[";
  for (size_t i = 0; i < p.solids.size(); ++i) {
    const Patch::Solid& b = p.solids[i];
    out += std::string(i ? ", " : "") + "[";
    int k = 0;
    for (float v : {b.min_x, b.min_y, b.min_z, b.max_x, b.max_y, b.max_z}) out += (k++ ? ", " : "") + JsonObject::number(v);
    out += "]";
  }
  return out + "]";
}

void check_sources(const Database& db, const std::vector<PropSource>& sources) {
  for (size_t i = 0; i < sources.size(); ++i) {
    const PropSource& s = sources[i];
    require(s.take >= 0 && s.take < static_cast<int>(db.takes.size()),
            "prop patch: source " + std::to_string(i) + " names take " + std::to_string(s.take) + ", but there are " +
                std::to_string(db.takes.size()));
    s.box.validate("prop patch: box of " + db.takes[s.take].source);
    validate_solids(s.solids, s.box, "prop patch: " + db.takes[s.take].source);
    require(same_solids(s.solids, sources[0].solids),
            "prop patch: the takes of one patch must have one prop: the solids given for " + db.takes[s.take].source +
                " differ from those of " + db.takes[sources[0].take].source);
    const PropBox& b0 = sources[0].box;
    require(std::abs(s.box.sx - b0.sx) < 0.01 && std::abs(s.box.sy - b0.sy) < 0.01 && std::abs(s.box.sz - b0.sz) < 0.01,
            "prop patch: the boxes of one patch must have one size (" + format_box(b0) + " vs " + format_box(s.box) +
                " for " + db.takes[s.take].source + ")");
  }
}

// Every complete stay (entry to exit) inside the grown boxes; throws when there is none.
std::vector<Found> find_stays(const Database& db, const GroundPath& path, const std::vector<PropSource>& sources,
                              const PropParams& params, PropBuildReport& report) {
  std::vector<Found> stays;
  for (const PropSource& prop : sources) {
    const PropSource s{prop.take, prop.box.grown(params.margin), {}};
    const auto crossings = find_box_crossings(db, path, s.take, s.box);
    if (crossings.empty())
      fail("prop patch: the box " + format_box(s.box) + " is never crossed in " + db.takes[s.take].source + ": " +
           closest_approach(db, path, s) + ". Move the box onto the take's path (ground frame, metres).");
    report.crossings += static_cast<int>(crossings.size());
    for (const Segment& g : stays_inside(db, crossings, s.take, params.min_inside_frames, report.removed))
      stays.push_back({g, s});
  }
  if (stays.empty()) {
    std::string why;
    for (const auto& r : report.removed)
      why += "\n  " + db.takes[r.take].source + " frames " + std::to_string(r.first - db.takes[r.take].first_frame) +
             "-" + std::to_string(r.last - db.takes[r.take].first_frame) + ": " + r.reason;
    fail("prop patch: no complete stay (entry to exit) inside the box; removed:" + why);
  }
  report.stays = static_cast<int>(stays.size());
  return stays;
}

// The portals of every stay and the merged ones the patch keeps.
struct StayPortals {
  std::vector<PortalSpec> entries, exits;           // per stay
  std::vector<int> entry_into, exit_into;           // per stay: the portal it was merged into
  std::vector<int> entry_index, exit_index;         // per portal kept: its index in the patch
  std::vector<PortalSpec> final_entries, final_exits;
};

StayPortals merge_stay_portals(const Database& db, const std::vector<Found>& stays, const PropParams& params,
                               PropBuildReport& report) {
  StayPortals sp;
  for (const Found& f : stays) {
    const Crossing& e = f.seg.entry;
    const Crossing& x = f.seg.exit;
    sp.entries.push_back({e.face, e.x, e.y, e.heading, e.frame, -1});
    sp.exits.push_back({x.face, x.x, x.y, x.heading, x.frame, -1});
  }
  std::vector<int> kept_entries, kept_exits;
  sp.entry_into = merge_portals(db, sp.entries, params, kept_entries);
  sp.exit_into = merge_portals(db, sp.exits, params, kept_exits);
  report.merged_entries = static_cast<int>(sp.entries.size() - kept_entries.size());
  report.merged_exits = static_cast<int>(sp.exits.size() - kept_exits.size());
  sp.entry_index.assign(sp.entries.size(), -1);
  sp.exit_index.assign(sp.exits.size(), -1);
  for (int k : kept_entries) {
    sp.entry_index[k] = static_cast<int>(sp.final_entries.size());
    sp.final_entries.push_back(sp.entries[k]);
  }
  for (int k : kept_exits) {
    sp.exit_index[k] = static_cast<int>(sp.final_exits.size());
    sp.final_exits.push_back(sp.exits[k]);
  }
  return sp;
}

// One connection per stay, edited at both ends onto the merged portals.
std::vector<ConnSpec> stay_connections(const std::vector<Found>& stays, const StayPortals& sp) {
  std::vector<ConnSpec> conns;
  for (size_t i = 0; i < stays.size(); ++i) {
    const Found& f = stays[i];
    const PlacedRun run = box_frame_run(f.src.box, f.seg.first, f.seg.end);
    ConnSpec k;
    k.entry = sp.entry_index[sp.entry_into[i]];
    k.exit = sp.exit_index[sp.exit_into[i]];
    k.runs.push_back(run);
    const PortalSpec& ke = sp.final_entries[k.entry];
    const PortalSpec& kx = sp.final_exits[k.exit];
    k.start_dx = ke.x - sp.entries[i].x;
    k.start_dy = ke.y - sp.entries[i].y;
    k.start_dyaw = mp::wrap_angle(ke.heading - sp.entries[i].heading);
    k.end_dx = kx.x - sp.exits[i].x;
    k.end_dy = kx.y - sp.exits[i].y;
    k.end_dyaw = mp::wrap_angle(kx.heading - sp.exits[i].heading);
    conns.push_back(k);
  }
  return conns;
}

std::string removed_json(const Database& db, const std::vector<RemovedSegment>& removed) {
  std::string list = "[";
  for (size_t i = 0; i < removed.size(); ++i) {
    const auto& r = removed[i];
    JsonObject o;
    o.add("take", db.takes[r.take].source)
        .add("first", r.first - db.takes[r.take].first_frame)
        .add("last", r.last - db.takes[r.take].first_frame)
        .add("reason", r.reason);
    list += (i ? ", " : "") + o.str();
  }
  return list + "]";
}

std::string prop_report_json(const Database& db, const std::vector<PropSource>& sources, const PropParams& params,
                             const PropBuildReport& report, const StayPortals& sp, size_t connections,
                             const std::string& solids) {
  std::string boxes = "[";
  for (size_t i = 0; i < sources.size(); ++i)
    boxes += (i ? ", " : "") + JsonObject::quote(db.takes[sources[i].take].source + " " + format_box(sources[i].box));
  boxes += "]";
  int frames = 0;
  for (const PropSource& s : sources) frames += db.takes[s.take].frame_count;
  JsonObject j;
  j.add("builder", "props")
      .add("patch", params.name)
      .add("kind", "prop")
      .add("motion_type", params.motion_type)
      .raw("boxes", boxes)
      .add("frames_in_sources", frames)
      .add("crossings", report.crossings)
      .add("stays", report.stays)
      .add("entries", static_cast<int>(sp.final_entries.size()))
      .add("exits", static_cast<int>(sp.final_exits.size()))
      .add("connections", static_cast<int>(connections))
      .add("merged_entries", report.merged_entries)
      .add("merged_exits", report.merged_exits)
      .raw("removed", removed_json(db, report.removed))
      .raw("feet", report.feet.json())
      .add("margin", params.margin)
      .raw("prop_in_patch", "[" + JsonObject::number(params.margin) + ", " + JsonObject::number(params.margin) + ", 0, " +
                                JsonObject::number(params.margin + sources[0].box.sx) + ", " +
                                JsonObject::number(params.margin + sources[0].box.sy) + ", " +
                                JsonObject::number(sources[0].box.sz) + "]")
      .raw("solids_in_patch", solids)
      .add("merge_distance", params.merge_distance)
      .add("merge_heading", params.merge_heading)
      .add("merge_pose", params.merge_pose);
  return j.str();
}

}  // namespace

std::vector<double> prop_floors(const Database& db, const std::vector<PropSource>& sources) {
  std::vector<double> out(db.takes.size(), 0.0);
  for (const PropSource& s : sources)
    if (s.take >= 0 && static_cast<size_t>(s.take) < out.size()) out[static_cast<size_t>(s.take)] = s.box.cz - 0.5 * s.box.sz;
  return out;
}

void validate_solids(const std::vector<Patch::Solid>& solids, const PropBox& box, const std::string& what) {
  const double tol = 0.01;
  for (size_t i = 0; i < solids.size(); ++i) {
    const Patch::Solid& s = solids[i];
    char buf[160];
    std::snprintf(buf, sizeof buf, "solid %zu (%.3f,%.3f,%.3f,%.3f,%.3f,%.3f)", i, s.min_x, s.min_y, s.min_z, s.max_x,
                  s.max_y, s.max_z);
    const bool finite = std::isfinite(s.min_x) && std::isfinite(s.min_y) && std::isfinite(s.min_z) &&
                        std::isfinite(s.max_x) && std::isfinite(s.max_y) && std::isfinite(s.max_z);
    require(finite && s.max_x > s.min_x && s.max_y > s.min_y && s.max_z > s.min_z,
            what + ": " + buf + " must be finite with min < max on every axis (MINX,MINY,MINZ,MAXX,MAXY,MAXZ)");
    require(s.min_x >= -tol && s.min_y >= -tol && s.min_z >= -tol && s.max_x <= box.sx + tol &&
                s.max_y <= box.sy + tol && s.max_z <= box.sz + tol,
            what + ": " + buf + " is not inside the box " + format_box(box) +
                " (solids are in the box frame: origin at its minimum corner, z from its bottom)");
  }
}

PropBuild build_prop_patch(const Database& db, const std::vector<PropSource>& sources, const PropParams& params) {
  validate_prop_params(params);
  require(!sources.empty(), "prop patch: no source takes given");
  require(db.fps > 0 && db.frame_count() > 1, "prop patch: the database has no motion");
  check_sources(db, sources);
  const GroundPath path = ground_path(db);

  PropBuild out;
  const std::vector<Found> stays = find_stays(db, path, sources, params, out.report);
  const StayPortals sp = merge_stay_portals(db, stays, params, out.report);
  const std::vector<ConnSpec> conns = stay_connections(stays, sp);

  const PropBox b0 = sources[0].box.grown(params.margin);
  std::vector<Patch> patches;
  patches.push_back(make_patch(params.name, PatchKind::Prop, params.motion_type, b0.sx, b0.sy, b0.sz, sp.final_entries,
                               sp.final_exits, conns, path));
  set_solids(patches.back(), sources[0], params.margin);
  const std::string solids = solids_json(patches.back());
  const std::vector<double> floors = prop_floors(db, sources);
  out.report.feet = check_feet(db, path, conns, solid_boxes(patches.back()), floors, params);
  out.library = assemble_library(db, path, std::move(patches), floors);
  out.report.json = prop_report_json(db, sources, params, out.report, sp, conns.size(), solids);
  out.library.build_info = out.report.json;
  return out;
}

}  // namespace mp::props
