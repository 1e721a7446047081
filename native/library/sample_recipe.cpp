#include "library/sample_recipe.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "common/angles.h"
#include "common/limits.h"
#include "common/parallel.h"
#include "library/patch.h"
#include "library/root_placement.h"

namespace mp {

double place_runs(const SampleRun* runs, std::int32_t run_count, const GroundView& g,
                  std::vector<RootSample>& out, std::vector<double>& arc) {
  double s = 0, px = 0, py = 0;
  bool any = false;
  for (std::int32_t i = 0; i < run_count; ++i) {
    const SampleRun& run = runs[i];
    const double cs = run.cos_theta, sn = run.sin_theta;
    for (std::int32_t f = run.first_frame; f < run.first_frame + run.frame_count; ++f) {
      const size_t at = static_cast<size_t>(f) * g.stride;
      const double x = cs * g.x[at] - sn * g.y[at] + run.tx;
      const double y = sn * g.x[at] + cs * g.y[at] + run.ty;
      if (any) s += std::hypot(x - px, y - py);
      any = true;
      px = x;
      py = y;
      RootSample r;
      r.frame = f;
      r.x = static_cast<float>(x);
      r.y = static_cast<float>(y);
      r.yaw = static_cast<float>(g.yaw[at] + run.theta);
      out.push_back(r);
      arc.push_back(s);
    }
  }
  return s;
}

void play_recipe(const SampleRecipe& recipe, const SampleRun* runs, const GroundView& g,
                 std::vector<RootSample>& out) {
  const size_t first = out.size();
  std::vector<double> arc;
  place_runs(runs + recipe.first_run, recipe.run_count, g, out, arc);
  // The edit, spread linearly in arc length (the float samples are edited,
  // as the builder always did).
  for (size_t i = 0; i < arc.size(); ++i) {
    const double u = recipe.length > 0 ? arc[i] / recipe.length : 0.0;
    RootSample& r = out[first + i];
    r.x = static_cast<float>(r.x + recipe.dx * u);
    r.y = static_cast<float>(r.y + recipe.dy * u);
    r.yaw = static_cast<float>(wrap_angle(r.yaw + recipe.dyaw * u));
  }
}

namespace {

bool finite_run(const SampleRun& r) {
  return std::isfinite(r.theta) && std::isfinite(r.cos_theta) && std::isfinite(r.sin_theta) && std::isfinite(r.tx) &&
         std::isfinite(r.ty);
}

bool finite_recipe(const SampleRecipe& r) {
  return std::isfinite(r.length) && r.length >= 0 && std::isfinite(r.dx) && std::isfinite(r.dy) &&
         std::isfinite(r.dyaw);
}

// Connections per chunk of the writer's check, at least: below that a
// thread costs more to start than it saves.
constexpr size_t kRecipesPerChunk = 2048;

GroundView library_ground(const LibraryMotion& m) {
  return {m.ground.data(), m.ground.data() + 1, m.ground.data() + 2, 3};
}

// Samples connection `i` (its recipe) plays, or a problem.
std::string recipe_runs_problem(const Patch& p, size_t i, std::int64_t& runs_used, std::int64_t& samples,
                                std::int64_t frames) {
  const SampleRecipe& r = p.recipes[i];
  const std::string at = "connection " + std::to_string(i) + " recipe: ";
  if (r.first_run != runs_used || r.run_count < 0 ||
      r.run_count > static_cast<std::int64_t>(p.recipe_runs.size()) - runs_used)
    return at + "runs " + std::to_string(r.first_run) + "+" + std::to_string(r.run_count) + " do not follow run " +
           std::to_string(runs_used) + " of " + std::to_string(p.recipe_runs.size());
  if (!finite_recipe(r)) return at + "edit or length not finite (or length < 0)";
  std::int64_t count = 0;
  for (std::int32_t k = 0; k < r.run_count; ++k) {
    const SampleRun& run = p.recipe_runs[static_cast<size_t>(runs_used + k)];
    if (run.frame_count < 0 || run.first_frame < 0 || run.first_frame > frames - run.frame_count)
      return at + "run plays frames " + std::to_string(run.first_frame) + "+" + std::to_string(run.frame_count) +
             " outside the motion's " + std::to_string(frames) + " frames";
    if (!finite_run(run)) return at + "run placement not finite";
    count += run.frame_count;
  }
  const Connection& c = p.connections[i];
  if (c.first_sample != samples || c.sample_count != count)
    return at + "plays " + std::to_string(count) + " samples from " + std::to_string(samples) +
           ", the connection says " + std::to_string(c.sample_count) + " from " + std::to_string(c.first_sample);
  runs_used += r.run_count;
  samples += count;
  return "";
}

}  // namespace

std::string recipe_problem(const Patch& p, const LibraryMotion& m) {
  const std::int64_t frames = m.frame_count();
  if (p.recipes.size() != p.connections.size())
    return std::to_string(p.recipes.size()) + " sample recipes for " + std::to_string(p.connections.size()) +
           " connections";
  if (m.ground.size() != 3 * static_cast<size_t>(frames))
    return "the motion's ground path has " + std::to_string(m.ground.size()) + " values, want frames x 3 = " +
           std::to_string(3 * frames);
  std::int64_t runs_used = 0, samples = 0;
  for (size_t i = 0; i < p.recipes.size(); ++i) {
    std::string problem = recipe_runs_problem(p, i, runs_used, samples, frames);
    if (!problem.empty()) return problem;
    if (samples > limits::kMaxLibrarySamples)
      return "the recipes play more than " + std::to_string(limits::kMaxLibrarySamples) + " samples";
  }
  if (runs_used != static_cast<std::int64_t>(p.recipe_runs.size()))
    return std::to_string(p.recipe_runs.size() - static_cast<size_t>(runs_used)) + " recipe runs no recipe plays";
  return "";
}

std::vector<RootSample> remake_samples(const Patch& p, const LibraryMotion& m) {
  size_t total = 0;
  for (const SampleRun& run : p.recipe_runs) total += static_cast<size_t>(run.frame_count);
  std::vector<RootSample> out;
  out.reserve(total);
  for (const SampleRecipe& r : p.recipes) play_recipe(r, p.recipe_runs.data(), library_ground(m), out);
  return out;
}

bool recipes_remake_samples(const Patch& p, const LibraryMotion& m) {
  for (const double v : m.ground)
    if (!std::isfinite(v)) return false;
  if (p.recipes.empty() || !recipe_problem(p, m).empty()) return false;
  // recipe_problem checked that connection i's samples follow i - 1's, as
  // many as its runs play: connection i's are p.samples[first_sample, +count).
  size_t total = 0;
  for (const SampleRun& run : p.recipe_runs) total += static_cast<size_t>(run.frame_count);
  if (total != p.samples.size()) return false;
  // Each connection is checked on its own (the file writer's check, serial
  // in a build otherwise), in contiguous chunks on all cores; a chunk
  // replays one recipe at a time into its own buffer, so nothing the size
  // of the samples is allocated.
  const size_t n = p.recipes.size();
  const int chunks = std::min(thread_count(0), static_cast<int>(std::min<size_t>(n / kRecipesPerChunk + 1, kMaxThreads)));
  std::vector<char> same(static_cast<size_t>(chunks), 1);
  parallel_chunks(n, chunks, [&](int chunk, size_t begin, size_t end) {
    std::vector<RootSample> remade;
    for (size_t i = begin; i < end; ++i) {
      remade.clear();
      play_recipe(p.recipes[i], p.recipe_runs.data(), library_ground(m), remade);
      // Bitwise (sizeof RootSample is four 4-byte fields, no padding).
      const RootSample* stored = p.samples.data() + p.connections[i].first_sample;
      if (!remade.empty() && std::memcmp(remade.data(), stored, remade.size() * sizeof(RootSample)) != 0) {
        same[static_cast<size_t>(chunk)] = 0;
        return;
      }
    }
  });
  return std::find(same.begin(), same.end(), 0) == same.end();
}

}  // namespace mp
