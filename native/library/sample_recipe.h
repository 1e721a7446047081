#pragma once
// How a tile connection's root samples are made, kept so the library file
// can store the recipe instead of the samples (docs/library_format.md,
// version 4): each connection plays runs of consecutive frames, each run
// placed by one rigid 2D transform of the motion's pelvis ground path, then
// the end-point edit is spread linearly in arc length. The tile builder
// makes its samples with play_recipe, and the file reader remakes them with
// it, so the samples are the same bit for bit. The run's cosine and sine are
// stored, not recomputed; what is left is IEEE arithmetic on stored doubles,
// std::remainder (exact) and std::hypot (the C library's, as the builder
// always used; the writer checks the recipe remakes the samples exactly).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace mp {

struct RootSample;
struct Patch;
struct LibraryMotion;

// Frames first_frame .. first_frame + frame_count - 1, placed at
// (cos * x - sin * y + tx, sin * x + cos * y + ty), yaw + theta.
struct SampleRun {
  std::int32_t first_frame = 0, frame_count = 0;
  double theta = 0, cos_theta = 1, sin_theta = 0, tx = 0, ty = 0;
};

// One connection: runs [first_run, first_run + run_count) of the patch's
// recipe runs, then the edit (dx, dy, dyaw) at arc length `length` [m].
struct SampleRecipe {
  std::int32_t first_run = 0, run_count = 0;
  double length = 0, dx = 0, dy = 0, dyaw = 0;
};

// The ground path the runs place: frame f's pelvis at (x[f * stride],
// y[f * stride]) with heading yaw[f * stride].
struct GroundView {
  const double *x = nullptr, *y = nullptr, *yaw = nullptr;
  std::size_t stride = 1;
};

// Appends the recipe's samples to `out` (frames as the runs number them).
// The caller checks run and frame ranges first.
void play_recipe(const SampleRecipe& recipe, const SampleRun* runs, const GroundView& ground,
                 std::vector<RootSample>& out);

// What keeps p's recipes from remaking its samples over `motion`'s ground
// path, "" when nothing: one recipe per connection, runs used in order and
// each once, frames inside the motion, connection i's samples right after
// connection i - 1's and as many as its runs play, all numbers finite, the
// total within limits::kMaxLibrarySamples. Needs no sample to be present, so
// the file reader checks with it before anything is allocated.
std::string recipe_problem(const Patch& p, const LibraryMotion& motion);

// The samples p's recipes make (recipe_problem(p, motion) must be "").
std::vector<RootSample> remake_samples(const Patch& p, const LibraryMotion& motion);

// True when p has recipes that remake its samples bit for bit (what the
// file writer asks before storing the recipes instead of the samples).
bool recipes_remake_samples(const Patch& p, const LibraryMotion& motion);

}  // namespace mp
