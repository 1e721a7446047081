// The connection search against a brute-force oracle: the same walks, and
// at every frame near the boundary every exit is looked at: those inside
// the documented window (the perimeter bins within 1.5 x reach of the
// point's perimeter coordinate and the heading cells within the heading
// reach, whole bins and cells, taken in that order) are tested, their
// similarity looked up in the exit frame's list, with no bit sets, slot
// runs, bounding boxes or cost bounds. The shortcuts claim to be exact, so
// the connections (every field, in order) and every count (walks, steps,
// exit tests, kept runs) must be the same. On the embedded sample's walk
// and turn takes, with and without jumps, with two tolerance settings (so
// the reach, the bins and the heading cells vary).
//
// (The window is the search's definition, not "every exit within reach":
// near a corner an exit on the other side can be within reach of a point
// yet outside 1.5 x reach along the perimeter, and is not tested.)
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "check.h"
#include "common/error.h"
#include "io/bvh_files.h"
#include "tiles/build_tile.h"
#include "tiles/connection_search.h"
#include "tiles/ground_path.h"
#include "tiles/portals.h"
#include "tiles/tile_geometry.h"

using namespace mp;

namespace {

struct Oracle {
  Oracle(const GroundPath& g, const SimilarityIndex& s, const PortalSet& ps, const TileParams& tp,
         std::vector<int> ends)
      : path(g), similar(s), portals(ps), p(tp), take_end(std::move(ends)) {}
  const GroundPath& path;
  const SimilarityIndex& similar;
  const PortalSet& portals;
  const TileParams& p;
  std::vector<int> take_end;
  SearchStats stats;
  int entry = -1;
  std::vector<FoundConnection> found;
  std::vector<PlacedRun> runs;
  std::vector<double> xs, ys, ss;

  bool similar_to_exit(int k, int exit) const {
    const int f = portals.exits[exit].frame;
    const std::int32_t* nb = similar.neighbours_of(f);
    return k == f || std::binary_search(nb, nb + similar.neighbour_count(f), k);
  }

  bool inside(double dx, double dy, double s) const {
    for (size_t i = 1; i < xs.size(); ++i) {
      const double u = s > 0 ? ss[i] / s : 0.0, x = xs[i] + dx * u, y = ys[i] + dy * u;
      if (x < -p.inside_tolerance || x > p.size + p.inside_tolerance || y < -p.inside_tolerance ||
          y > p.size + p.inside_tolerance)
        return false;
    }
    return true;
  }

  // Exit x's place in the window around perimeter coordinate `at` and
  // heading `yaw` (bin rank, heading cell rank), or {-1, -1} outside it.
  std::pair<int, int> window_place(int x, double at, double radius, double yaw, double yaw_radius) const {
    const double perimeter = 4 * p.size, two_pi = 2 * M_PI;
    const int bins = std::max(1, static_cast<int>(std::ceil(perimeter / std::max(0.05, p.max_position_edit))));
    const double width = perimeter / bins;
    const int cells = std::max(1, static_cast<int>(std::floor(two_pi / std::max(0.05, p.max_heading_edit))));
    const double cell_width = two_pi / cells;
    const PortalSeed& e = portals.exits[x];
    const int bin = std::clamp(static_cast<int>(perimeter_coordinate(e.x, e.y, p.size) / width), 0, bins - 1);
    const int cell = std::clamp(static_cast<int>((wrap_angle(e.heading) + M_PI) / cell_width), 0, cells - 1);
    const int lo = static_cast<int>(std::floor((at - radius) / width));
    const int hi = static_cast<int>(std::floor((at + radius) / width));
    const int hlo = static_cast<int>(std::floor((yaw - yaw_radius + M_PI) / cell_width));
    const int hhi = static_cast<int>(std::floor((yaw + yaw_radius + M_PI) / cell_width));
    const int i = ((bin - lo) % bins + bins) % bins, j = ((cell - hlo) % cells + cells) % cells;
    if (i >= std::min(hi - lo + 1, bins) || j >= std::min(hhi - hlo + 1, cells)) return {-1, -1};
    return {i, j};
  }

  void test_all_exits(int k, double qx, double qy, double theta, double s, double reach) {
    const double yaw_reach = std::min(p.max_heading_edit, p.heading_edit_per_metre * s);
    const double yaw = wrap_angle(path.yaw[k] + theta);
    std::vector<std::pair<std::pair<int, int>, int>> window;  // (place, exit), tested in this order
    for (int x = 0; x < static_cast<int>(portals.exits.size()); ++x) {
      const auto place = window_place(x, perimeter_coordinate(qx, qy, p.size), 1.5 * reach + 1e-9, yaw, yaw_reach);
      if (place.first >= 0 && similar_to_exit(k, x)) window.push_back({place, x});
    }
    std::sort(window.begin(), window.end());
    stats.exit_tests += static_cast<std::int64_t>(window.size());
    for (const auto& placed : window) {
      const int x = placed.second;  // a lambda below captures it (C++17 cannot capture a structured binding)
      const PortalSeed& e = portals.exits[x];
      const double dx = e.x - qx, dy = e.y - qy;
      const double dyaw = wrap_angle(e.heading - yaw);
      if (dx * dx + dy * dy > reach * reach || std::abs(dyaw) > yaw_reach) continue;
      const double cost = std::hypot(dx, dy) / std::max(p.max_position_edit, 1e-9) +
                          std::abs(dyaw) / std::max(p.max_heading_edit, 1e-9) +
                          0.5 * static_cast<double>(runs.size() - 1);
      auto kept = std::find_if(found.begin(), found.end(), [&](const FoundConnection& c) { return c.exit == x; });
      if ((kept != found.end() && kept->cost <= cost) || !inside(dx, dy, s)) continue;
      ++stats.candidates;
      FoundConnection c{entry, x, runs, k, s, dx, dy, dyaw, cost};
      if (kept != found.end()) *kept = c;
      else found.push_back(c);
    }
  }

  void walk(int start, double theta, double tx, double ty, double s, int jumps) {
    const size_t mark = xs.size();
    runs.push_back({start, 0, theta, tx, ty});
    const double c = std::cos(theta), sn = std::sin(theta);
    const int max_frames = std::max(1, static_cast<int>(std::lround(p.max_duration * p.fps)));
    for (int k = start; k < take_end[start]; ++k) {
      ++stats.steps;
      const double qx = c * path.x[k] - sn * path.y[k] + tx, qy = sn * path.x[k] + c * path.y[k] + ty;
      if (!xs.empty()) s += std::sqrt((qx - xs.back()) * (qx - xs.back()) + (qy - ys.back()) * (qy - ys.back()));
      const double reach = std::min(p.max_position_edit, p.position_edit_per_metre * s);
      if (!xs.empty() && s >= p.min_length && boundary_distance(qx, qy, p.size) <= reach)
        test_all_exits(k, qx, qy, theta, s, reach);
      if (outside_distance(qx, qy, p.size) > reach + 1e-9 || static_cast<int>(xs.size()) >= max_frames) break;
      xs.push_back(qx);
      ys.push_back(qy);
      ss.push_back(s);
      ++runs.back().count;
      if (jumps >= p.max_jumps || take_end[start] - k > p.jump_window) continue;
      for (const int j : jump_targets(k)) {
        const double t2 = theta + path.yaw[k] - path.yaw[j], c2 = std::cos(t2), s2 = std::sin(t2);
        walk(j + 1, t2, qx - (c2 * path.x[j] - s2 * path.y[j]), qy - (s2 * path.x[j] + c2 * path.y[j]), s, jumps + 1);
      }
    }
    runs.pop_back();
    xs.resize(mark);
    ys.resize(mark);
    ss.resize(mark);
  }

  // Local minima of frame f's distances along each take, nearest first.
  std::vector<int> minima(int f) const {
    const int n = similar.neighbour_count(f);
    const std::int32_t* nb = similar.neighbours_of(f);
    const float* d = similar.distances_of(f);
    std::vector<int> at;
    for (int i = 0; i < n; ++i)
      if (!(i > 0 && nb[i - 1] == nb[i] - 1 && d[i - 1] < d[i]) && !(i + 1 < n && nb[i + 1] == nb[i] + 1 && d[i + 1] <= d[i]))
        at.push_back(i);
    std::stable_sort(at.begin(), at.end(), [&](int a, int b) { return d[a] < d[b]; });
    std::vector<int> frames;
    for (int i : at) frames.push_back(nb[i]);
    return frames;
  }

  std::vector<int> jump_targets(int k) const {
    std::vector<int> kept;
    for (const int j : minima(k)) {
      if (static_cast<int>(kept.size()) >= p.jump_fanout) break;
      if (j + 1 >= take_end[j] || (take_end[j] == take_end[k] && std::abs(j - k) < 10)) continue;
      kept.push_back(j);
    }
    return kept;
  }

  std::vector<FoundConnection> search(int entry_limit) {
    std::vector<FoundConnection> all;
    for (entry = 0; entry < entry_limit; ++entry) {
      const PortalSeed& en = portals.entries[entry];
      std::vector<int> starts = {en.frame};
      for (int f : minima(en.frame)) starts.push_back(f);
      found.clear();
      for (const int a : starts) {
        if (a + 1 >= take_end[a]) continue;
        ++stats.start_frames;
        const double theta = en.heading - path.yaw[a], c = std::cos(theta), s = std::sin(theta);
        walk(a, theta, en.x - (c * path.x[a] - s * path.y[a]), en.y - (s * path.x[a] + c * path.y[a]), 0.0, 0);
      }
      all.insert(all.end(), found.begin(), found.end());
    }
    return all;
  }
};

bool same_connection(const FoundConnection& a, const FoundConnection& b) {
  if (a.entry != b.entry || a.exit != b.exit || a.end_frame != b.end_frame || a.runs.size() != b.runs.size())
    return false;
  for (size_t i = 0; i < a.runs.size(); ++i) {
    const PlacedRun &r = a.runs[i], &q = b.runs[i];
    if (r.first != q.first || r.count != q.count || r.theta != q.theta || r.tx != q.tx || r.ty != q.ty) return false;
  }
  return a.length == b.length && a.dx == b.dx && a.dy == b.dy && a.dyaw == b.dyaw && a.cost == b.cost;
}

// The sample's first 12 normal walk takes (plain copies made by CMake,
// native/tests/CMakeLists.txt): few enough for a brute-force search.
Database sample_walks() {
  std::vector<std::string> files;
  for (const auto& f : std::filesystem::directory_iterator(MP_PLAIN_SAMPLE_DIR)) files.push_back(f.path().string());
  std::sort(files.begin(), files.end());
  require(files.size() == 12, std::string(MP_PLAIN_SAMPLE_DIR) + ": expected the 12 takes CMake copies there");
  LoadOptions load;
  load.bvh.scale = 0.01;
  load.target_fps = 30.0;
  return load_bvh_files(files, load);
}

void check_against_oracle(const Database& db, const TileParams& p) {
  const GroundPath path = ground_path(db);
  PortalSet portals = find_crossings(db, path, p);
  const int searched = portals.base_count;
  add_symmetric_copies(portals, p.size);
  const SimilarityIndex similar =
      compute_similarity_rows(db, TileBuildOptions{}.similarity, similarity_rows_read(db, portals, p));
  SearchStats stats;
  const std::vector<FoundConnection> fast = search_connections(path, db, similar, portals, searched, p, &stats);
  std::vector<int> take_end(static_cast<size_t>(db.frame_count()));
  for (const Take& t : db.takes)
    for (int f = t.first_frame; f < t.first_frame + t.frame_count; ++f) take_end[f] = t.first_frame + t.frame_count;
  Oracle oracle(path, similar, portals, p, std::move(take_end));
  const std::vector<FoundConnection> slow = oracle.search(searched);
  CHECK(slow.size() > 100);  // the comparison has something to compare
  CHECK(fast.size() == slow.size());
  size_t same = 0;
  for (size_t i = 0; i < std::min(fast.size(), slow.size()); ++i) same += same_connection(fast[i], slow[i]);
  CHECK(same == slow.size());
  CHECK(stats.start_frames == oracle.stats.start_frames);
  CHECK(stats.steps == oracle.stats.steps);
  CHECK(stats.candidates == oracle.stats.candidates);
  CHECK(stats.exit_tests == oracle.stats.exit_tests);
}

}  // namespace

TEST(connection_search_matches_a_brute_force_search) {
  const Database db = sample_walks();
  TileParams p;
  p.threads = 2;
  check_against_oracle(db, p);  // defaults: one jump
  p.max_jumps = 0;
  p.max_position_edit = 0.3;  // wider bins, more exits in reach
  p.position_edit_per_metre = 0.25;
  p.max_heading_edit = 0.6;
  p.grid_offsets = 1;
  check_against_oracle(db, p);
}
