#include "tiles/build_tile.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "common/error.h"
#include "tiles/connection_search.h"
#include "tiles/connection_table.h"
#include "tiles/ground_path.h"
#include "tiles/json_text.h"
#include "tiles/library_motion.h"
#include "tiles/parallel_chunks.h"
#include "tiles/portals.h"
#include "tiles/pruning.h"
#include "tiles/source_report.h"
#include "tiles/tile_kinds.h"

namespace mp {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

void check_range(bool ok, const char* name, const std::string& limit) {
  if (!ok) fail(std::string("tile parameter ") + name + " must be " + limit);
}

void check_database(const Database& db, const TileParams& p) {
  validate_tile_params(p);
  db.validate();
  require(std::abs(db.fps - p.fps) <= 1e-4 * p.fps,
          "build tile: database is at " + std::to_string(db.fps) + " fps, the tile wants " + std::to_string(p.fps) +
              " fps (resample first)");
}

void check_similarity(const Database& db, const SimilarityIndex& similar) {
  require(similar.frame_count() == db.frame_count(), "build tile: similarity index does not match the database");
}

// The pelvis must stand at a human height: a check that the database is in metres.
void check_metres(const GroundPath& path) {
  double mean_height = 0;
  for (double h : path.height) mean_height += h;
  mean_height /= path.frame_count();
  require(mean_height > 0.2 && mean_height < 3.0,
          "build tile: mean pelvis height is " + std::to_string(mean_height) +
              " units; the database must be in metres (scale 0.01 for centimetre files)");
}

// Thin after pruning (thinning first can starve an entry of its only
// surviving way to a side): per entry and exit side keep the cheapest few
// alive connections, then prune again so the result stays complete.
// Returns the pairs the second pruning removed.
int thin_connections(const PortalSet& portals, const ConnectionTable& found, const PruneInput& prune,
                     int per_side, int threads, PruneResult& pruned) {
  // By entry, then cost, then index: the order of a stable sort by (entry,
  // cost), with the keys side by side instead of behind each connection
  // (the comparisons read two connections' memory each: most of thinning's
  // time on the 267-take build).
  struct Key {
    int entry, exit;
    double cost;
    size_t c;
  };
  std::vector<Key> keys;
  for (size_t c = 0; c < found.size(); ++c)
    if (pruned.connection_alive[c]) keys.push_back({found.entry(c), found.exit(c), found.cost(c), c});
  // A total order (the index breaks ties), so the parallel sort gives the
  // one order std::sort would.
  parallel_sort(keys, threads, [](const Key& a, const Key& b) {
    if (a.entry != b.entry) return a.entry < b.entry;
    if (a.cost < b.cost) return true;
    if (b.cost < a.cost) return false;
    return a.c < b.c;
  });
  std::vector<int> kept(portals.entries.size() * 4, 0);
  PruneInput thin = prune;
  thin.conn_entry.clear();
  thin.conn_exit.clear();
  std::vector<size_t> index_of;
  for (const Key& key : keys) {
    int& k = kept[static_cast<size_t>(key.entry) * 4 + static_cast<int>(portals.exits[key.exit].side) % 4];
    if (k++ >= per_side) continue;
    thin.conn_entry.push_back(key.entry);
    thin.conn_exit.push_back(key.exit);
    index_of.push_back(key.c);
  }
  const PruneResult again = prune_for_completeness(thin);
  std::vector<char> connection_alive(found.size(), 0);
  for (size_t i = 0; i < index_of.size(); ++i) connection_alive[index_of[i]] = again.connection_alive[i];
  int removed = 0;
  for (size_t e = 0; e < pruned.pair_alive.size(); ++e)
    if (pruned.pair_alive[e] && !again.pair_alive[e]) ++removed;
  for (size_t e = 0; e < pruned.pair_alive.size(); ++e) pruned.pair_alive[e] = pruned.pair_alive[e] && again.pair_alive[e];
  pruned.connection_alive = std::move(connection_alive);
  pruned.rounds += again.rounds;
  return removed;
}

// Pruning for completeness, then thinning when asked.
PruneResult prune_once(const PruneInput& prune, const ConnectionTable& found, const PortalSet& portals,
                       const TileParams& p, int& removed_by_thinning) {
  PruneResult pruned = prune_for_completeness(prune);
  removed_by_thinning = 0;
  if (p.max_connections_per_side > 0)
    removed_by_thinning =
        thin_connections(portals, found, prune, p.max_connections_per_side, tile_threads(p.threads), pruned);
  return pruned;
}

bool any_alive(const PruneResult& r) { return std::find(r.pair_alive.begin(), r.pair_alive.end(), 1) != r.pair_alive.end(); }

// Rule (a) by p.family (tile_params.h); `family` gets the rule used ("omni",
// "turns", "lanes", "straight lanes"; "none" without rule (a)).
PruneResult prune_tile(const PortalSet& portals, const ConnectionTable& found, const TileParams& p,
                       int& removed_by_thinning, std::string& family) {
  PruneInput prune;
  prune.pairs = static_cast<int>(portals.entries.size());
  for (const PortalSeed& x : portals.exits) prune.exit_side.push_back(x.side);
  prune.conn_entry = found.entries();
  prune.conn_exit = found.exits();
  prune.require_omni = p.require_omni;
  prune.keep_largest_scc = p.keep_largest_scc;
  family = p.require_omni ? "omni" : "none";
  if (p.require_omni && p.family == "lanes") {
    use_lane_rule(prune);
    family = "lanes";
  } else if (p.require_omni && p.family == "turns") {
    use_turn_rule(prune);
    family = "turns";
  }
  PruneResult pruned = prune_once(prune, found, portals, p, removed_by_thinning);
  if (!p.require_omni || p.family != "auto" || any_alive(pruned)) return pruned;
  // Turns but no U-turn within a tile: every kind but dead ends.
  use_turn_rule(prune);
  family = "turns";
  pruned = prune_once(prune, found, portals, p, removed_by_thinning);
  if (any_alive(pruned)) return pruned;
  // Straight-only data: no entry leaves by all four sides. Lanes with dead
  // ends (straight on and back), else straight lanes alone.
  for (const bool back : {true, false}) {
    use_lane_rule(prune, back);
    family = back ? "lanes" : "straight lanes";
    pruned = prune_once(prune, found, portals, p, removed_by_thinning);
    if (any_alive(pruned)) break;
  }
  return pruned;
}

// The alive entry/exit pairs as the tile's portals (pose frames still source
// frames); new_index: old pair -> new index, -1 when pruned.
void add_tile_portals(const PortalSet& portals, const PruneResult& pruned, Patch& tile, std::vector<int>& new_index) {
  new_index.assign(portals.entries.size(), -1);
  for (size_t i = 0; i < portals.entries.size(); ++i) {
    if (!pruned.pair_alive[i]) continue;
    new_index[i] = static_cast<int>(tile.entries.size());
    for (int which = 0; which < 2; ++which) {
      const PortalSeed& s = which == 0 ? portals.entries[i] : portals.exits[i];
      Portal q;
      q.side = s.side;
      q.x = static_cast<float>(s.x);
      q.y = static_cast<float>(s.y);
      q.heading = static_cast<float>(s.heading);
      q.pose_frame = s.frame;  // remapped below
      q.partner = which == 1 ? new_index[i] : -1;
      (which == 0 ? tile.entries : tile.exits).push_back(q);
    }
  }
}

// Connections, recipes, recipe runs and samples of a stretch of the
// connection order, numbered from 0 (append_piece shifts them).
struct AssemblyPiece {
  std::vector<Connection> connections;
  std::vector<SampleRecipe> recipes;
  std::vector<SampleRun> runs;
  std::vector<RootSample> samples;
  int jumps = 0;
};

void assemble_piece(const ConnectionTable& found, const std::vector<size_t>& order, size_t begin,
                    size_t end, const std::vector<int>& new_index, const GroundPath& path, AssemblyPiece& piece) {
  for (size_t i = begin; i < end; ++i) {
    const FoundConnection f = found.connection(order[i]);
    Connection k;
    k.entry = new_index[f.entry];
    k.exit = new_index[f.exit];
    k.first_sample = static_cast<std::int32_t>(piece.samples.size());
    piece.recipes.push_back(connection_recipe(f, piece.runs));
    play_recipe(piece.recipes.back(), piece.runs.data(), ground_view(path), piece.samples);
    k.sample_count = static_cast<std::int32_t>(piece.samples.size()) - k.first_sample;
    k.jumps = f.jumps();
    piece.jumps += k.jumps;
    k.edit_dx = static_cast<float>(f.dx);
    k.edit_dy = static_cast<float>(f.dy);
    k.edit_dyaw = static_cast<float>(f.dyaw);
    piece.connections.push_back(k);
  }
}

void append_piece(AssemblyPiece& piece, Patch& tile) {
  const auto first_run = static_cast<std::int32_t>(tile.recipe_runs.size());
  const auto first_sample = static_cast<std::int32_t>(tile.samples.size());
  for (SampleRecipe& r : piece.recipes) r.first_run += first_run;
  for (Connection& k : piece.connections) k.first_sample += first_sample;
  tile.recipes.insert(tile.recipes.end(), piece.recipes.begin(), piece.recipes.end());
  tile.recipe_runs.insert(tile.recipe_runs.end(), piece.runs.begin(), piece.runs.end());
  tile.samples.insert(tile.samples.end(), piece.samples.begin(), piece.samples.end());
  tile.connections.insert(tile.connections.end(), piece.connections.begin(), piece.connections.end());
  piece = AssemblyPiece();
}

// The alive connections, ordered by (entry, exit), with their samples
// (source frames). Returns the jumps they make. Stretches of that order are
// played on `threads` threads and joined in order: the same bytes as one.
int add_tile_connections(const ConnectionTable& found, const PruneResult& pruned,
                         const std::vector<int>& new_index, const GroundPath& path, Patch& tile, int threads) {
  std::vector<size_t> order;
  for (size_t c = 0; c < found.size(); ++c)
    if (pruned.connection_alive[c]) order.push_back(c);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return new_index[found.entry(a)] != new_index[found.entry(b)] ? new_index[found.entry(a)] < new_index[found.entry(b)]
                                                                  : new_index[found.exit(a)] < new_index[found.exit(b)];
  });
  const int chunks = order.size() < 1024 ? 1 : tile_threads(threads);
  std::vector<AssemblyPiece> pieces(static_cast<size_t>(chunks));
  parallel_chunks(order.size(), chunks, [&](int c, size_t begin, size_t end) {
    assemble_piece(found, order, begin, end, new_index, path, pieces[static_cast<size_t>(c)]);
  });
  size_t samples = tile.samples.size();
  for (const AssemblyPiece& piece : pieces) samples += piece.samples.size();
  tile.samples.reserve(samples);
  int total_jumps = 0;
  for (AssemblyPiece& piece : pieces) {
    total_jumps += piece.jumps;
    append_piece(piece, tile);
  }
  return total_jumps;
}

// Library frames in source order (keeps takes contiguous in the file): the
// tile's frames renumbered; returns library frame -> source frame.
std::vector<int> remap_to_library_frames(int source_frame_count, Patch& tile) {
  std::vector<int> source_frames;  // library frame -> source frame, in first use order
  std::vector<int> library_frame(static_cast<size_t>(source_frame_count), -1);
  auto use_frame = [&](int f) {
    if (library_frame[f] < 0) {
      library_frame[f] = static_cast<int>(source_frames.size());
      source_frames.push_back(f);
    }
  };
  for (const RootSample& s : tile.samples) use_frame(s.frame);
  for (const Portal& q : tile.entries) use_frame(q.pose_frame);
  for (const Portal& q : tile.exits) use_frame(q.pose_frame);
  std::vector<int> sorted = source_frames;
  std::sort(sorted.begin(), sorted.end());
  for (size_t i = 0; i < sorted.size(); ++i) library_frame[sorted[i]] = static_cast<int>(i);
  for (RootSample& s : tile.samples) s.frame = library_frame[s.frame];
  // A run's frames are consecutive source frames, all used, so they stay
  // consecutive library frames (a run that plays nothing points at frame 0).
  for (SampleRun& run : tile.recipe_runs) run.first_frame = run.frame_count > 0 ? library_frame[run.first_frame] : 0;
  for (Portal& q : tile.entries) q.pose_frame = library_frame[q.pose_frame];
  for (Portal& q : tile.exits) q.pose_frame = library_frame[q.pose_frame];
  return sorted;
}

// The ground path of the library frames (source frames `sorted`), frames x 3:
// what the connections' recipes place (LibraryMotion::ground).
std::vector<double> ground_of_frames(const GroundPath& path, const std::vector<int>& sorted) {
  std::vector<double> ground;
  ground.reserve(sorted.size() * 3);
  for (int f : sorted) ground.insert(ground.end(), {path.x[f], path.y[f], path.yaw[f]});
  return ground;
}

// The numbers of one build, for the report.
struct TileCounts {
  int crossings = 0, removed_by_thinning = 0, total_jumps = 0, frames_used = 0;
  std::string family;  // the ways-out rule pruning used (prune_tile)
  size_t found_base = 0, found = 0, entries_before_pruning = 0;
};

JsonObject counts_json(const Database& db, const SimilarityIndex& similar, const Patch& tile, const TileCounts& n,
                       const PruneResult& pruned, const SearchStats& stats) {
  int per_side_entries[4] = {0, 0, 0, 0}, per_side_exits[4] = {0, 0, 0, 0};
  for (const Portal& q : tile.entries) ++per_side_entries[static_cast<int>(q.side)];
  for (const Portal& q : tile.exits) ++per_side_exits[static_cast<int>(q.side)];
  std::vector<int> complete;
  for (int m = 1; m < 16; ++m)
    if ((tile.complete_masks >> m) & 1) complete.push_back(m);
  JsonObject counts;
  counts.add("source_frames", db.frame_count())
      .add("takes", static_cast<int>(db.takes.size()))
      .add("frames_used", n.frames_used)
      .add("similarity_rows", similar.listed_count())
      .add("similar_pairs_searched", static_cast<long long>(similar.pair_count()))
      .add("crossings", n.crossings)
      .add("entries_before_pruning", static_cast<int>(n.entries_before_pruning))
      .add("connections_searched", static_cast<long long>(n.found_base))
      .add("connections_before_pruning", static_cast<long long>(n.found))
      .add("removed_by_omni", pruned.removed_by_omni)
      .add("removed_by_scc", pruned.removed_by_scc)
      .add("removed_by_thinning", n.removed_by_thinning)
      .add("pruning_rounds", pruned.rounds)
      .add("entries", static_cast<int>(tile.entries.size()))
      .add("exits", static_cast<int>(tile.exits.size()))
      .add("connections", static_cast<int>(tile.connections.size()))
      .add("samples", static_cast<int>(tile.samples.size()))
      .add("jumps", n.total_jumps)
      .add("entries_per_side", std::vector<int>(per_side_entries, per_side_entries + 4))
      .add("exits_per_side", std::vector<int>(per_side_exits, per_side_exits + 4))
      .add("complete_masks", complete)
      .add("start_frames", static_cast<long long>(stats.start_frames))
      .add("steps", static_cast<long long>(stats.steps))
      .add("exit_tests", static_cast<long long>(stats.exit_tests))
      .add("candidates", static_cast<long long>(stats.candidates));
  // Only when it is not the omni rule: omni builds keep the report they had.
  if (n.family != "omni") counts.add("family", n.family);
  return counts;
}

JsonObject params_json(const TileParams& p, const SimilarityParams& sp) {
  JsonObject params;
  params.add("size", p.size)
      .add("fps", p.fps)
      .add("grid_offsets", p.grid_offsets)
      .add("symmetry", p.symmetry)
      .add("corner_margin", p.corner_margin)
      .add("max_position_edit", p.max_position_edit)
      .add("position_edit_per_metre", p.position_edit_per_metre)
      .add("max_heading_edit", p.max_heading_edit)
      .add("heading_edit_per_metre", p.heading_edit_per_metre)
      .add("min_length", p.min_length)
      .add("max_duration", p.max_duration)
      .add("inside_tolerance", p.inside_tolerance)
      .add("max_jumps", p.max_jumps)
      .add("jump_window", p.jump_window)
      .add("jump_fanout", p.jump_fanout)
      .add("max_starts", p.max_starts)
      .add("local_minima_only", p.local_minima_only)
      .add("max_connections_per_side", p.max_connections_per_side)
      .add("require_omni", p.require_omni)
      .add("keep_largest_scc", p.keep_largest_scc)
      .add("similarity_threshold", sp.threshold)
      .add("similarity_velocity_weight", sp.velocity_weight)
      .add("similarity_root_velocity_weight", sp.root_velocity_weight)
      .add("similarity_top_k", sp.top_k);
  if (p.family != "auto") params.add("family", p.family);  // omni builds keep the report they had
  return params;
}

JsonObject motion_json(double fold_err, const GroundPath& path) {
  JsonObject motion;
  motion.add("fold_error_m", fold_err)
      .raw("forward_axis", "[" + JsonObject::number(path.forward_axis.x()) + ", " +
                               JsonObject::number(path.forward_axis.y()) + ", " +
                               JsonObject::number(path.forward_axis.z()) + "]");
  return motion;
}

}  // namespace

void validate_tile_params(const TileParams& p) {
  check_range(std::isfinite(p.size) && p.size > 0, "size", "> 0 m");
  check_range(std::isfinite(p.fps) && p.fps > 0, "fps", "> 0");
  check_range(p.grid_offsets >= 1 && p.grid_offsets <= 8, "grid_offsets", "in 1..8");
  check_range(p.corner_margin >= 0 && p.corner_margin < p.size / 2, "corner_margin", ">= 0 and < size / 2");
  check_range(p.max_position_edit >= 0 && std::isfinite(p.max_position_edit), "max_position_edit", ">= 0 m");
  check_range(p.position_edit_per_metre >= 0 && std::isfinite(p.position_edit_per_metre), "position_edit_per_metre", ">= 0");
  check_range(p.max_heading_edit >= 0 && std::isfinite(p.max_heading_edit), "max_heading_edit", ">= 0 rad");
  check_range(p.heading_edit_per_metre >= 0 && std::isfinite(p.heading_edit_per_metre), "heading_edit_per_metre", ">= 0");
  check_range(p.min_length >= 0 && std::isfinite(p.min_length), "min_length", ">= 0 m");
  check_range(p.max_duration > 0 && std::isfinite(p.max_duration), "max_duration", "> 0 s");
  check_range(p.inside_tolerance >= 0 && std::isfinite(p.inside_tolerance), "inside_tolerance", ">= 0 m");
  check_range(p.max_jumps >= 0 && p.max_jumps <= 8, "max_jumps", "in 0..8");
  check_range(p.jump_window >= 1, "jump_window", ">= 1 frame");
  check_range(p.jump_fanout >= 1, "jump_fanout", ">= 1");
  check_range(p.max_starts >= 0, "max_starts", ">= 0");
  check_range(p.max_connections_per_side >= 0, "max_connections_per_side", ">= 0");
  check_range(p.threads >= 0, "threads", ">= 0");
  check_range(p.family == "auto" || p.family == "omni" || p.family == "turns" || p.family == "lanes", "family",
              "auto, omni, turns or lanes");
}

namespace {

// What the build needs before the similarity: the ground path and the
// entries and exits (the similarity rows the search reads follow from them).
struct TileInputs {
  GroundPath path;
  double fold_err = 0;
  PortalSet portals;
  int crossings = 0;
  double seconds_ground_path = 0, seconds_crossings = 0;
};

TileInputs tile_inputs(const Database& db, const TileParams& p, Progress* progress) {
  TileInputs in;
  auto t = Clock::now();
  check_cancelled(progress);
  report_progress(progress, "ground path", 0.0);
  in.path = ground_path(db);
  check_metres(in.path);
  in.fold_err = fold_error(db);
  in.seconds_ground_path = seconds_since(t);

  t = Clock::now();
  report_progress(progress, "crossings", 0.0);
  in.portals = find_crossings(db, in.path, p);
  in.crossings = in.portals.base_count;
  if (p.symmetry) add_symmetric_copies(in.portals, p.size);
  in.seconds_crossings = seconds_since(t);
  return in;
}

Library build_from_inputs(const Database& db, const SimilarityIndex& similar, const TileBuildOptions& options,
                          TileInputs inputs, Progress* progress, double similarity_seconds);

}  // namespace

Library build_tile(const Database& input, const TileBuildOptions& options, Progress* progress) {
  validate_tile_params(options.tile);
  require(input.frame_count() > 1, "build tile: the database needs at least two frames");
  const bool resample_needed = std::abs(input.fps - options.tile.fps) > 1e-4 * options.tile.fps;
  Database resampled;
  if (resample_needed) resampled = resample(input, options.tile.fps);
  const Database& db = resample_needed ? resampled : input;
  check_database(db, options.tile);
  TileInputs inputs = tile_inputs(db, options.tile, progress);
  // Only the rows the connection search reads (a small share of the frames:
  // entries, exits, frames near take ends): the same connections for a
  // fraction of the pair search.
  report_progress(progress, "similarity", 0.0);
  const auto t0 = Clock::now();
  const SimilarityIndex similar = compute_similarity_rows(
      db, options.similarity, similarity_rows_read(db, inputs.portals, options.tile), progress);
  return build_from_inputs(db, similar, options, std::move(inputs), progress, seconds_since(t0));
}

Library build_tile_with_similarity(const Database& db, const SimilarityIndex& similar,
                                   const TileBuildOptions& options, Progress* progress,
                                   double similarity_seconds) {
  check_database(db, options.tile);
  check_similarity(db, similar);
  TileInputs inputs = tile_inputs(db, options.tile, progress);
  return build_from_inputs(db, similar, options, std::move(inputs), progress, similarity_seconds);
}

namespace {

Library build_from_inputs(const Database& db, const SimilarityIndex& similar, const TileBuildOptions& options,
                          TileInputs inputs, Progress* progress, double similarity_seconds) {
  const TileParams& p = options.tile;
  check_similarity(db, similar);
  JsonObject times;
  times.add("similarity", similarity_seconds)
      .add("ground_path", inputs.seconds_ground_path)
      .add("crossings", inputs.seconds_crossings);
  const auto total = Clock::now();
  TileCounts n;
  const GroundPath& path = inputs.path;
  PortalSet& portals = inputs.portals;
  n.crossings = inputs.crossings;

  // Connecting motions.
  auto t = Clock::now();
  SearchStats stats;
  const int searched = p.symmetry ? portals.base_count : static_cast<int>(portals.entries.size());
  std::vector<FoundConnection> base = search_connections(path, db, similar, portals, searched, p, &stats, progress);
  n.found_base = base.size();
  // With symmetry the turned copies are numbered but made only for the
  // connections that survive pruning (ConnectionTable).
  const ConnectionTable found(std::move(base), p.symmetry ? 4 : 1, searched, p.size);
  n.found = found.size();
  n.entries_before_pruning = portals.entries.size();
  times.add("connections", seconds_since(t));

  // Pruning.
  t = Clock::now();
  report_progress(progress, "pruning", 0.0);
  check_cancelled(progress);
  PruneResult pruned = prune_tile(portals, found, p, n.removed_by_thinning, n.family);
  times.add("pruning", seconds_since(t));
  const TurnCoverage turns = count_turns(portals, found);
  const std::vector<SourceUsage> usage =
      count_source_usage(db, similar, portals, found, BuildOutcome{&pruned.pair_alive, &pruned.connection_alive});

  // Assembly: compact indices, samples, library motion of the used frames.
  t = Clock::now();
  report_progress(progress, "assembly", 0.0);
  Library lib;
  Patch tile;
  tile.name = p.name;
  tile.kind = PatchKind::Tile;
  tile.motion_type = p.motion_type;
  tile.size_x = tile.size_y = static_cast<float>(p.size);
  tile.size_z = 0;
  std::vector<int> new_index;
  add_tile_portals(portals, pruned, tile, new_index);
  n.total_jumps = add_tile_connections(found, pruned, new_index, path, tile, p.threads);
  const std::vector<int> sorted = remap_to_library_frames(db.frame_count(), tile);
  n.frames_used = static_cast<int>(sorted.size());
  lib.motion = make_library_motion(db, path, sorted);
  lib.motion.ground = ground_of_frames(path, sorted);
  assign_tile_kinds(tile);
  times.add("assembly", seconds_since(t));
  times.add("build_total",
            seconds_since(total) + similarity_seconds + inputs.seconds_ground_path + inputs.seconds_crossings);

  // Report.
  JsonObject info;
  info.add("builder", "tile")
      .add("params", params_json(p, similar.params))
      .add("counts", counts_json(db, similar, tile, n, pruned, stats))
      .add("seconds", times)
      .add("motion", motion_json(inputs.fold_err, path));
  info.raw("sources", source_usage_json(usage)).raw("turns", turn_coverage_json(turns));
  lib.build_info = info.str();
  lib.patches.push_back(std::move(tile));
  report_progress(progress, "done", 1.0);
  return lib;
}

}  // namespace

}  // namespace mp
