#pragma once
// The one root-sample placement loop. Tile connections (play_recipe, in
// sample_recipe.h) and prop patches (props/patch_assembly.cpp, with their
// own edit) both place their root samples with it, so the two agree bit for
// bit on how a run of frames lands on the ground.
#include <cstdint>
#include <vector>

#include "library/sample_recipe.h"

namespace mp {

// runs[0 .. run_count) played in order, each frame placed rigidly by its run
// and appended to `out` unedited, its root arc length from the first
// appended sample appended to `arc`; returns the total arc length [m]
// (std::hypot between consecutive placed points). The caller checks run and
// frame ranges first. Defined in sample_recipe.cpp, beside play_recipe.
double place_runs(const SampleRun* runs, std::int32_t run_count, const GroundView& ground,
                  std::vector<RootSample>& out, std::vector<double>& arc);

}  // namespace mp
