#include "props/patch_assembly.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"
#include "library/root_placement.h"
#include "tiles/library_motion.h"

namespace mp::props {

namespace {

// c's runs placed on the path, unedited (library/root_placement.h, the
// tile builder's placement; cosine and sine taken as connection_recipe
// takes them): samples to `out`, arc lengths to `arc`; the total [m].
double place(const ConnSpec& c, const GroundPath& path, std::vector<RootSample>& out, std::vector<double>& arc) {
  std::vector<SampleRun> runs;
  runs.reserve(c.runs.size());
  for (const PlacedRun& run : c.runs)
    runs.push_back({run.first, run.count, run.theta, std::cos(run.theta), std::sin(run.theta), run.tx, run.ty});
  return place_runs(runs.data(), static_cast<std::int32_t>(runs.size()), ground_view(path), out, arc);
}

}  // namespace

PlacedRun box_frame_run(const PropBox& box, int first, int end) {
  PlacedRun run;
  run.first = first;
  run.count = end - first;
  run.theta = -box.yaw;
  const double c = std::cos(run.theta), s = std::sin(run.theta);
  run.tx = -(c * box.cx - s * box.cy) + 0.5 * box.sx;
  run.ty = -(s * box.cx + c * box.cy) + 0.5 * box.sy;
  return run;
}

double placed_length(const ConnSpec& c, const GroundPath& path) {
  std::vector<RootSample> samples;
  std::vector<double> arc;
  return place(c, path, samples, arc);
}

void append_samples(const ConnSpec& c, const GroundPath& path, std::vector<RootSample>& out) {
  const size_t first = out.size();
  std::vector<double> arc;
  const double s = place(c, path, out, arc);
  // Arc-length parameter; time when the root does not move (a seat).
  const size_t n = arc.size();
  for (size_t i = 0; i < n; ++i) {
    const double u = s > 1e-6 ? arc[i] / s : (n > 1 ? static_cast<double>(i) / static_cast<double>(n - 1) : 0.0);
    RootSample& r = out[first + i];
    r.x = static_cast<float>(r.x + (1 - u) * c.start_dx + u * c.end_dx);
    r.y = static_cast<float>(r.y + (1 - u) * c.start_dy + u * c.end_dy);
    r.yaw = static_cast<float>(mp::wrap_angle(r.yaw + (1 - u) * c.start_dyaw + u * c.end_dyaw));
  }
}

Patch make_patch(const std::string& name, PatchKind kind, const std::string& motion_type, double sx, double sy,
                 double sz, const std::vector<PortalSpec>& entries, const std::vector<PortalSpec>& exits,
                 const std::vector<ConnSpec>& connections, const GroundPath& path) {
  Patch p;
  p.name = name;
  p.kind = kind;
  p.motion_type = motion_type;
  p.size_x = static_cast<float>(sx);
  p.size_y = static_cast<float>(sy);
  p.size_z = static_cast<float>(sz);
  p.open_sides = 0;
  auto portal = [&](const PortalSpec& s) {
    Portal q;
    q.side = Side::Face;
    q.face = s.face;
    q.x = static_cast<float>(s.x);
    q.y = static_cast<float>(s.y);
    q.heading = static_cast<float>(mp::wrap_angle(s.heading));
    q.pose_frame = s.frame;
    q.partner = s.partner;
    p.open_sides = static_cast<std::uint8_t>(p.open_sides | (1u << s.face));
    return q;
  };
  for (const PortalSpec& s : entries) p.entries.push_back(portal(s));
  for (const PortalSpec& s : exits) p.exits.push_back(portal(s));
  for (const ConnSpec& c : connections) {
    require(c.entry >= 0 && c.entry < static_cast<int>(entries.size()) && c.exit >= 0 &&
                c.exit < static_cast<int>(exits.size()),
            "prop patch assembly: connection portal out of range");
    Connection k;
    k.entry = c.entry;
    k.exit = c.exit;
    k.first_sample = static_cast<std::int32_t>(p.samples.size());
    append_samples(c, path, p.samples);
    k.sample_count = static_cast<std::int32_t>(p.samples.size()) - k.first_sample;
    k.jumps = static_cast<std::int32_t>(c.runs.size()) - 1;
    k.edit_dx = static_cast<float>(c.end_dx);
    k.edit_dy = static_cast<float>(c.end_dy);
    k.edit_dyaw = static_cast<float>(c.end_dyaw);
    p.connections.push_back(k);
  }
  return p;
}

Library assemble_library(const Database& db, const GroundPath& path, std::vector<Patch> patches,
                         const std::vector<double>& take_floor) {
  std::vector<char> used(static_cast<size_t>(db.frame_count()), 0);
  for (const Patch& p : patches) {
    for (const RootSample& s : p.samples) used[s.frame] = 1;
    for (const Portal& q : p.entries) used[q.pose_frame] = 1;
    for (const Portal& q : p.exits) used[q.pose_frame] = 1;
  }
  std::vector<int> frames, library_frame(used.size(), -1);
  for (size_t f = 0; f < used.size(); ++f)
    if (used[f]) {
      library_frame[f] = static_cast<int>(frames.size());
      frames.push_back(static_cast<int>(f));
    }
  for (Patch& p : patches) {
    for (RootSample& s : p.samples) s.frame = library_frame[s.frame];
    for (Portal& q : p.entries) q.pose_frame = library_frame[q.pose_frame];
    for (Portal& q : p.exits) q.pose_frame = library_frame[q.pose_frame];
  }
  Library lib;
  lib.motion = make_library_motion(db, path, frames);
  for (size_t i = 0; i < frames.size(); ++i) {
    const int take = db.take_of(frames[i]);
    const double dz = take >= 0 && static_cast<size_t>(take) < take_floor.size() ? take_floor[static_cast<size_t>(take)] : 0;
    lib.motion.root_offsets[3 * i + 2] -= static_cast<float>(dz);
  }
  lib.patches = std::move(patches);
  return lib;
}

}  // namespace mp::props
