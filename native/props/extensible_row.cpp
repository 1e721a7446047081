#include "props/extensible_row.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <map>

#include "common/error.h"
#include "props/patch_assembly.h"
#include "similarity/similarity.h"
#include "tiles/ground_path.h"
#include "tiles/json_text.h"
#include "tiles/pruning.h"

namespace mp::props {

namespace {

struct Through {
  Segment seg;
  PropBox cell;   // the cell box of its source
  int dir = 0;    // 0: + (west -> east), 1: - (east -> west)
  double over = 0;  // fractional frame when the pelvis passes the obstacle's centre line
};

// Raw ground pose of the path at a fractional frame.
void pose_at(const GroundPath& g, double t, double& x, double& y, double& yaw) {
  const int f = std::clamp(static_cast<int>(std::floor(t)), 0, g.frame_count() - 1);
  const int h = std::min(f + 1, g.frame_count() - 1);
  const double u = t - f;
  x = g.x[f] + u * (g.x[h] - g.x[f]);
  y = g.y[f] + u * (g.y[h] - g.y[f]);
  yaw = g.yaw[f] + u * (g.yaw[h] - g.yaw[f]);
}

// Rigid 2D placement that maps the raw ground pose (x, y, yaw) onto (X, Y, H).
PlacedRun place(double x, double y, double yaw, double X, double Y, double H) {
  PlacedRun r;
  r.theta = H - yaw;
  const double c = std::cos(r.theta), s = std::sin(r.theta);
  r.tx = X - (c * x - s * y);
  r.ty = Y - (s * x + c * y);
  return r;
}

void apply(const PlacedRun& r, double x, double y, double& X, double& Y) {
  const double c = std::cos(r.theta), s = std::sin(r.theta);
  X = c * x - s * y + r.tx;
  Y = s * x + c * y + r.ty;
}

// The captured crossings that run along the row from one end face to the
// other, with the moment each passes the obstacle's centre line.
std::vector<Through> collect_through(const Database& db, const GroundPath& path, const std::vector<PropSource>& sources,
                                     const RowParams& params, RowBuildReport& report) {
  const double L = params.spacing, W = params.width;
  std::vector<Through> through;
  for (const PropSource& s : sources) {
    require(s.take >= 0 && s.take < static_cast<int>(db.takes.size()), "extensible row: take index out of range");
    s.box.validate("extensible row: obstacle box of " + db.takes[s.take].source);
    require(s.box.sx < L, "extensible row: the obstacle (" + format_box(s.box) + ") is deeper than the spacing " +
                              std::to_string(L) + " m");
    const PropBox cell{s.box.cx, s.box.cy, s.box.cz, L, W, s.box.sz, s.box.yaw};
    const auto crossings = find_box_crossings(db, path, s.take, cell);
    if (crossings.empty())
      fail("extensible row: the row cell " + format_box(cell) + " is never crossed in " + db.takes[s.take].source);
    for (const Segment& g : stays_inside(db, crossings, s.take, params.prop.min_inside_frames, report.removed)) {
      const bool plus = g.entry.face == 3 && g.exit.face == 1;
      const bool minus = g.entry.face == 1 && g.exit.face == 3;
      if (!plus && !minus) {
        report.removed.push_back({g.take, g.first, g.end - 1,
                                  "does not run along the row: enters face " + std::to_string(g.entry.face) +
                                      ", leaves face " + std::to_string(g.exit.face)});
        continue;
      }
      Through t{g, cell, plus ? 0 : 1, 0.0};
      // Moment the pelvis passes the obstacle's centre line (x = L / 2 in the cell).
      t.over = 0.5 * (g.entry.time + g.exit.time);
      for (int f = g.first - 1; f < g.end; ++f) {
        const double a = to_box(cell, path.x[f], path.y[f]).x - 0.5 * L;
        const double b = to_box(cell, path.x[f + 1], path.y[f + 1]).x - 0.5 * L;
        if ((a <= 0) != (b <= 0)) {
          t.over = f + a / (a - b);
          break;
        }
      }
      through.push_back(t);
      ++report.through[t.dir];
    }
  }
  require(!through.empty(), "extensible row: no take crosses the row from one end face to the other");
  return through;
}

// Per direction: exits and their partner entries.
struct DirSet {
  std::vector<int> stays;              // index into `through`
  std::vector<PortalSpec> exits, partners;
  std::vector<ConnSpec> conns;         // entry = partner index, exit = exit index (within direction)
};

void split_directions(const std::vector<Through>& through, double L, DirSet (&dir)[2]) {
  for (size_t i = 0; i < through.size(); ++i) {
    const Through& t = through[i];
    DirSet& d = dir[t.dir];
    d.stays.push_back(static_cast<int>(i));
    const Crossing& x = t.seg.exit;
    PortalSpec ex{x.face, x.x, x.y, x.heading, x.frame, -1};
    PortalSpec en = ex;
    en.face = x.face == 1 ? 3 : 1;
    en.x = x.face == 1 ? 0.0 : L;
    d.exits.push_back(ex);
    d.partners.push_back(en);
  }
}

// The connection search from one partner entry of one direction: keeps the
// cheapest connection per exit (see the header).
class EntrySearch {
 public:
  EntrySearch(const Database& db, const GroundPath& path, const RowParams& params, const DirSet& d, int entry)
      : db_(db), path_(path), params_(params), d_(d), entry_(entry) {}

  // Finish a connection with the crossing `t` played from `run.first`
  // (placed by `run`) after the runs already in `prefix`.
  void finish(const ConnSpec& prefix, PlacedRun run, const Through& t, double pose_cost);
  bool in_approach(const Through& t, int a) const {
    return a >= t.seg.first - params_.start_window && a < static_cast<int>(std::floor(t.over)) - 2;
  }
  const std::map<int, std::pair<double, ConnSpec>>& best() const { return best_; }

 private:
  // Ends connection c at exit x (its end edit and exit set, end_pose = the
  // pose distance there); false when it misses (edit too large, pose too
  // different, not over the obstacle, outside the row's width).
  bool end_at(size_t x, const Through& t, ConnSpec& c, double Xe, double Ye, double He, double Xo, double pos_lim,
              double yaw_lim, double& end_pose) const;

  const Database& db_;
  const GroundPath& path_;
  const RowParams& params_;
  const DirSet& d_;
  int entry_;
  std::map<int, std::pair<double, ConnSpec>> best_;  // per exit
};

void EntrySearch::finish(const ConnSpec& prefix, PlacedRun run, const Through& t, double pose_cost) {
  const TileParams& ed = params_.edit;
  run.count = t.seg.end - run.first;
  if (run.count < params_.prop.min_inside_frames) return;
  ConnSpec c = prefix;
  c.entry = entry_;
  c.runs.push_back(run);
  const double length = placed_length(c, path_);
  if (length < ed.min_length) return;
  double xe, ye, yaw_e, Xe, Ye;
  pose_at(path_, t.seg.exit.time, xe, ye, yaw_e);
  apply(run, xe, ye, Xe, Ye);
  const double He = yaw_e + run.theta;
  const double pos_lim = std::min(ed.max_position_edit, ed.position_edit_per_metre * length);
  const double yaw_lim = std::min(ed.max_heading_edit, ed.heading_edit_per_metre * length);
  double xo, yo, yaw_o, Xo, Yo;  // where the pelvis passes over the obstacle, unedited
  pose_at(path_, t.over, xo, yo, yaw_o);
  apply(run, xo, yo, Xo, Yo);
  for (size_t x = 0; x < d_.exits.size(); ++x) {
    double end_pose = 0;
    if (!end_at(x, t, c, Xe, Ye, He, Xo, pos_lim, yaw_lim, end_pose)) continue;
    const double cost = std::hypot(c.end_dx, c.end_dy) / std::max(pos_lim, 1e-9) +
                        std::abs(c.end_dyaw) / std::max(yaw_lim, 1e-9) + (pose_cost + end_pose) / params_.pose_threshold +
                        0.5 * static_cast<double>(c.runs.size() - 1);
    auto it = best_.find(static_cast<int>(x));
    if (it == best_.end() || cost < it->second.first) best_[static_cast<int>(x)] = {cost, c};
  }
}

bool EntrySearch::end_at(size_t x, const Through& t, ConnSpec& c, double Xe, double Ye, double He, double Xo,
                         double pos_lim, double yaw_lim, double& end_pose) const {
  const TileParams& ed = params_.edit;
  const double threshold = params_.pose_threshold;
  const PortalSpec& ex = d_.exits[x];
  const double dx = ex.x - Xe, dy = ex.y - Ye, dyaw = mp::wrap_angle(ex.heading - He);
  if (std::hypot(dx, dy) > pos_lim || std::abs(dyaw) > yaw_lim) return false;
  end_pose =
      ex.frame == t.seg.exit.frame ? 0.0 : frame_distance(db_, t.seg.exit.frame, ex.frame, params_.prop.similarity);
  if (end_pose >= threshold) return false;
  // The pelvis must pass the obstacle's centre line near the cell
  // centre (edit included: about half of it at the middle).
  if (std::abs(Xo + 0.5 * dx - 0.5 * params_.spacing) > params_.over_tolerance) return false;
  c.end_dx = dx;
  c.end_dy = dy;
  c.end_dyaw = dyaw;
  c.exit = static_cast<int>(x);
  std::vector<RootSample> samples;
  append_samples(c, path_, samples);
  for (const RootSample& r : samples)  // stay inside the row's width
    if (r.y < -ed.inside_tolerance || r.y > params_.width + ed.inside_tolerance) return false;
  return true;
}

// (1) Direct: start at a frame of a captured approach similar to the
// entry's pose, placed rigidly at the entry.
void direct_starts(EntrySearch& search, const Database& db, const GroundPath& path, const std::vector<Through>& through,
                   const DirSet& d, const PortalSpec& en, const RowParams& params, RowBuildReport& report) {
  for (int si : d.stays) {
    const Through& t = through[si];
    const Take& tk = db.takes[t.seg.take];
    for (int a = t.seg.first - params.start_window; a <= t.seg.first + params.start_window; ++a) {
      if (a < tk.first_frame || !search.in_approach(t, a)) continue;
      ++report.searched_starts;
      const double pose = a == en.frame ? 0.0 : frame_distance(db, en.frame, a, params.prop.similarity);
      if (pose >= params.pose_threshold) continue;
      PlacedRun run = place(path.x[a], path.y[a], path.yaw[a], en.x, en.y, en.heading);
      run.first = a;
      search.finish(ConnSpec{}, run, t, pose);
    }
  }
}

// (2) Walk on: play the captured walk after the exit (the exit's own
// continuation, so the entry pose is exact), then jump (a motion-graph
// transition at a similar frame) into a captured approach. k: direction.
void walk_on_starts(EntrySearch& search, const Database& db, const GroundPath& path, const SimilarityIndex& similar,
                    const std::vector<Through>& through, const DirSet& d, const Through& own, const PortalSpec& en, int k,
                    const RowParams& params, RowBuildReport& report) {
  const double L = params.spacing, W = params.width;
  const Take& tk = db.takes[own.seg.take];
  const int g0 = own.seg.end;  // first frame after the exit crossing
  double xc, yc, yaw_c;
  pose_at(path, own.seg.exit.time, xc, yc, yaw_c);
  PlacedRun walk = place(xc, yc, yaw_c, en.x, en.y, en.heading);
  walk.first = g0;
  for (int g = g0 + 1; g < tk.first_frame + tk.frame_count; ++g) {
    double X, Y;
    apply(walk, path.x[g], path.y[g], X, Y);
    const double along = k == 0 ? X : L - X;  // distance into the cell
    if (along > 0.5 * L - 0.3 || Y < 0 || Y > W) break;  // must jump before the obstacle
    for (int n = 0; n < similar.neighbour_count(g); ++n) {
      const int a = similar.neighbours_of(g)[n];
      for (int si : d.stays) {
        const Through& t = through[si];
        if (!search.in_approach(t, a)) continue;
        ++report.searched_starts;
        ConnSpec prefix;
        PlacedRun w = walk;
        w.count = g - g0;
        prefix.runs.push_back(w);
        const double H = path.yaw[g] + walk.theta;
        PlacedRun run = place(path.x[a], path.y[a], path.yaw[a], X, Y, H);
        run.first = a;
        search.finish(prefix, run, t, similar.distances_of(g)[n]);
      }
    }
  }
}

// Connection search from every partner entry of both directions.
void search_connections(const Database& db, const GroundPath& path, const std::vector<Through>& through,
                        const RowParams& params, DirSet (&dir)[2], RowBuildReport& report) {
  // Motion-graph transitions for the walk-on search.
  SimilarityParams jump_params = params.prop.similarity;
  jump_params.threshold = params.jump_threshold;
  const SimilarityIndex similar = compute_similarity(db, jump_params);
  for (int k = 0; k < 2; ++k) {
    DirSet& d = dir[k];
    for (size_t e = 0; e < d.partners.size(); ++e) {
      const PortalSpec& en = d.partners[e];
      EntrySearch search(db, path, params, d, static_cast<int>(e));
      direct_starts(search, db, path, through, d, en, params, report);
      walk_on_starts(search, db, path, similar, through, d, through[d.stays[e]], en, k, params, report);
      for (auto& [x, pc] : search.best()) d.conns.push_back(pc.second);
    }
    report.found_connections += static_cast<int>(d.conns.size());
  }
}

// Prune each direction: largest strongly connected component of the
// folded middle (exit i -> partner entry i).
void prune_directions(const DirSet (&dir)[2], std::vector<char> (&alive)[2], std::vector<char> (&conn_alive)[2],
                      RowBuildReport& report) {
  for (int k = 0; k < 2; ++k) {
    const DirSet& d = dir[k];
    PruneInput in;
    in.pairs = static_cast<int>(d.exits.size());
    in.exit_side.assign(d.exits.size(), k == 0 ? Side::East : Side::West);
    for (const ConnSpec& c : d.conns) {
      in.conn_entry.push_back(c.entry);
      in.conn_exit.push_back(c.exit);
    }
    in.require_omni = false;
    in.keep_largest_scc = true;
    const PruneResult r = prune_for_completeness(in);
    alive[k] = r.pair_alive;
    conn_alive[k] = r.connection_alive;
    report.pruned_pairs[k] = r.removed_by_scc;
  }
  int alive_total = 0;
  for (int k = 0; k < 2; ++k)
    for (char a : alive[k]) alive_total += a;
  require(alive_total > 0, "extensible row: no crossing can follow another (no partner entry connects to an exit); "
                           "try a larger spacing or a looser similarity threshold");
}

// One part's portals and connections.
struct PartSpec {
  std::vector<PortalSpec> entries, exits;
  std::vector<ConnSpec> conns;
};

// The middle part: partner entry i and exit i of the alive pairs, +
// first; index[k][i] = the shared number of pair i of direction k.
PartSpec middle_part(const DirSet (&dir)[2], const std::vector<char> (&alive)[2], const std::vector<char> (&conn_alive)[2],
                     std::vector<int> (&index)[2]) {
  PartSpec m;
  for (int k = 0; k < 2; ++k) {
    index[k].assign(dir[k].exits.size(), -1);
    for (size_t i = 0; i < dir[k].exits.size(); ++i) {
      if (!alive[k][i]) continue;
      index[k][i] = static_cast<int>(m.exits.size());
      PortalSpec x = dir[k].exits[i];
      x.partner = index[k][i];
      m.exits.push_back(x);
      m.entries.push_back(dir[k].partners[i]);
    }
  }
  for (int k = 0; k < 2; ++k)
    for (size_t c = 0; c < dir[k].conns.size(); ++c) {
      if (!conn_alive[k][c]) continue;
      ConnSpec s = dir[k].conns[c];
      s.entry = index[k][s.entry];
      s.exit = index[k][s.exit];
      m.conns.push_back(s);
    }
  return m;
}

// An end part: the middle, its outer face's exits onto the floor, plus the
// captured crossings of direction k whose exit survived, from their own entries.
PartSpec end_part(const PartSpec& middle, const DirSet& d, const std::vector<char>& alive, const std::vector<int>& index,
                  const std::vector<Through>& through, int outer_face) {
  PartSpec out = middle;
  for (PortalSpec& x : out.exits)
    if (x.face == outer_face) x.partner = -1;  // onto the floor
  for (size_t i = 0; i < d.stays.size(); ++i) {
    if (!alive[i]) continue;
    const Through& t = through[d.stays[i]];
    const Crossing& en = t.seg.entry;
    const PlacedRun run = box_frame_run(t.cell, t.seg.first, t.seg.end);
    ConnSpec cs;
    cs.entry = static_cast<int>(out.entries.size());
    cs.exit = index[i];
    cs.runs.push_back(run);
    out.entries.push_back({en.face, en.x, en.y, en.heading, en.frame, -1});
    out.conns.push_back(cs);
  }
  return out;
}

// The three parts as patches, the obstacle standing at the centre of every
// cell (it may be wider than the row).
std::vector<Patch> row_patches(const PartSpec& lo, const PartSpec& mid, const PartSpec& hi, const PropBox& ob,
                               const GroundPath& path, const RowParams& params) {
  const double L = params.spacing, W = params.width, H = ob.sz;
  const std::string& nm = params.prop.name;
  const std::string& type = params.prop.motion_type;
  std::vector<Patch> patches;
  patches.push_back(make_patch(nm + ".lower", PatchKind::ExtensibleEnd, type, L, W, H, lo.entries, lo.exits, lo.conns, path));
  patches.push_back(
      make_patch(nm + ".middle", PatchKind::ExtensibleMiddle, type, L, W, H, mid.entries, mid.exits, mid.conns, path));
  patches.push_back(make_patch(nm + ".upper", PatchKind::ExtensibleEnd, type, L, W, H, hi.entries, hi.exits, hi.conns, path));
  const Patch::Solid solid{static_cast<float>(0.5 * (L - ob.sx)), static_cast<float>(0.5 * (W - ob.sy)), 0.0f,
                           static_cast<float>(0.5 * (L + ob.sx)), static_cast<float>(0.5 * (W + ob.sy)),
                           static_cast<float>(ob.sz)};
  for (Patch& p : patches) p.solid = solid;
  return patches;
}

// Period from the data: obstacle centres of one take along the row axis
// (0 when every take passes only one obstacle).
double measured_period(const GroundPath& path, const std::vector<Through>& through, double L) {
  std::map<int, std::vector<double>> centres;
  for (const Through& t : through) {
    double x, y, yaw;
    pose_at(path, t.over, x, y, yaw);
    centres[t.seg.take].push_back(to_box(t.cell, x, y).x);
  }
  double period = 0;
  for (auto& [take, xs] : centres) {
    std::sort(xs.begin(), xs.end());
    for (size_t i = 1; i < xs.size(); ++i)
      if (xs[i] - xs[i - 1] > 0.5 * L) period = xs[i] - xs[i - 1];
  }
  return period;
}

std::string row_report_json(const RowBuild& out, const RowParams& params, const PartSpec& lo, const PartSpec& mid,
                            const PartSpec& hi) {
  std::vector<int> checks;
  for (int k = 0; k <= 4; ++k) checks.push_back(check_row(out.library, k).dead_end_free ? 1 : 0);
  const RowBuildReport& r = out.report;
  JsonObject j;
  j.add("builder", "props")
      .add("kind", "extensible_row")
      .add("patch", params.prop.name)
      .add("spacing", params.spacing)
      .add("width", params.width)
      .add("period_measured", r.period_measured)
      .add("through_plus", r.through[0])
      .add("through_minus", r.through[1])
      .add("searched_starts", r.searched_starts)
      .add("found_connections", r.found_connections)
      .add("pruned_pairs_plus", r.pruned_pairs[0])
      .add("pruned_pairs_minus", r.pruned_pairs[1])
      .add("removed_stays", static_cast<int>(r.removed.size()))
      .add("lower_entries", static_cast<int>(lo.entries.size()))
      .add("lower_connections", static_cast<int>(lo.conns.size()))
      .add("middle_entries", static_cast<int>(mid.entries.size()))
      .add("middle_connections", static_cast<int>(mid.conns.size()))
      .add("upper_entries", static_cast<int>(hi.entries.size()))
      .add("upper_connections", static_cast<int>(hi.conns.size()))
      .add("dead_end_free_k0_to_4", checks)
      .raw("feet", r.feet.json());
  return j.str();
}

}  // namespace

RowBuild build_extensible_row(const Database& db, const std::vector<PropSource>& sources, const RowParams& params) {
  validate_row_params(params);
  require(!sources.empty(), "extensible row: no source takes given");
  const GroundPath path = ground_path(db);
  RowBuild out;
  const std::vector<Through> through = collect_through(db, path, sources, params, out.report);
  DirSet dir[2];
  split_directions(through, params.spacing, dir);
  search_connections(db, path, through, params, dir, out.report);
  std::vector<char> alive[2], conn_alive[2];
  prune_directions(dir, alive, conn_alive, out.report);

  std::vector<int> index[2];
  const PartSpec mid = middle_part(dir, alive, conn_alive, index);
  const PartSpec lo = end_part(mid, dir[0], alive[0], index[0], through, 3);
  const PartSpec hi = end_part(mid, dir[1], alive[1], index[1], through, 1);
  std::vector<Patch> patches = row_patches(lo, mid, hi, sources[0].box, path, params);
  const std::vector<Patch::Solid> solids = solid_boxes(patches.front());  // one for every part
  const std::vector<double> floors = prop_floors(db, sources);
  out.library = assemble_library(db, path, std::move(patches), floors);
  {
    // Every connection once: the lower end's, then the upper end's own.
    std::vector<ConnSpec> all = lo.conns;
    all.insert(all.end(), hi.conns.begin() + static_cast<long>(mid.conns.size()), hi.conns.end());
    out.report.feet = check_feet(db, path, all, solids, floors, params.prop);
  }
  out.report.period_measured = measured_period(path, through, params.spacing);
  out.report.json = row_report_json(out, params, lo, mid, hi);
  out.library.build_info = out.report.json;
  return out;
}

RowCheck check_row(const Library& row, int k) {
  require(row.patches.size() >= 3, "check_row: the library needs the lower end, middle and upper end patches");
  require(k >= 0, "check_row: k must be >= 0");
  RowCheck out;
  const int parts = k + 2;
  auto patch_of = [&](int part) -> const Patch& {
    return part == 0 ? row.patches[0] : part == parts - 1 ? row.patches[2] : row.patches[1];
  };
  // Node ids: per part, entries then exits; then FLOOR_W, FLOOR_E.
  std::vector<int> base(parts + 1, 0);
  for (int p = 0; p < parts; ++p)
    base[p + 1] = base[p] + static_cast<int>(patch_of(p).entries.size() + patch_of(p).exits.size());
  const int floor_w = base[parts], floor_e = floor_w + 1, n = floor_e + 1;
  std::vector<std::vector<int>> adj(n), radj(n);
  auto edge = [&](int a, int b) {
    adj[a].push_back(b);
    radj[b].push_back(a);
    ++out.edges;
  };
  for (int p = 0; p < parts; ++p) {
    const Patch& q = patch_of(p);
    const int ne = static_cast<int>(q.entries.size());
    for (const Connection& c : q.connections) edge(base[p] + c.entry, base[p] + ne + c.exit);
    for (int x = 0; x < static_cast<int>(q.exits.size()); ++x) {
      const Portal& ex = q.exits[x];
      const int from = base[p] + ne + x;
      const int next = ex.face == 1 ? p + 1 : p - 1;
      if (next < 0) {
        edge(from, floor_w);
      } else if (next >= parts) {
        edge(from, floor_e);
      } else if (ex.partner >= 0 && ex.partner < static_cast<int>(patch_of(next).entries.size())) {
        edge(from, base[next] + ex.partner);
      } else if (out.problem.empty()) {
        out.problem = "part " + std::to_string(p) + " exit " + std::to_string(x) + " has no partner entry";
      }
    }
    for (int e = 0; e < ne; ++e) {
      const Portal& en = q.entries[e];
      if (p == 0 && en.face == 3) edge(floor_w, base[p] + e);
      if (p == parts - 1 && en.face == 1) edge(floor_e, base[p] + e);
    }
  }
  out.nodes = n;
  auto reach = [&](const std::vector<std::vector<int>>& g, std::vector<int> starts) {
    std::vector<char> seen(n, 0);
    std::deque<int> todo(starts.begin(), starts.end());
    for (int s : starts) seen[s] = 1;
    while (!todo.empty()) {
      const int v = todo.front();
      todo.pop_front();
      for (int w : g[v])
        if (!seen[w]) {
          seen[w] = 1;
          todo.push_back(w);
        }
    }
    return seen;
  };
  const auto from_floor = reach(adj, {floor_w, floor_e});
  const auto to_floor = reach(radj, {floor_w, floor_e});
  for (int v = 0; v < floor_w && out.problem.empty(); ++v)
    if (!from_floor[v] || !to_floor[v]) {
      int p = 0;
      while (base[p + 1] <= v) ++p;
      out.problem = "part " + std::to_string(p) + " node " + std::to_string(v - base[p]) +
                    (!from_floor[v] ? " is never reached from the floor" : " never leads back to the floor");
    }
  // Crossings: W floor reaches E floor without passing the E floor's own edges first.
  std::vector<std::vector<int>> fwd = adj, bwd = adj;
  fwd[floor_e].clear();
  bwd[floor_w].clear();
  out.crosses_forward = reach(fwd, {floor_w})[floor_e] != 0;
  out.crosses_backward = reach(bwd, {floor_e})[floor_w] != 0;
  out.dead_end_free = out.problem.empty();
  return out;
}

}  // namespace mp::props
