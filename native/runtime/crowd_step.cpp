// Crowd::step: planning of every frame (crowd.cpp, phase 1) and pose
// synthesis (crowd_synthesis.h, phase 2), the synthesis overlapped with
// the planning on the crowd's threads (crowd_pipeline.h).
#include <algorithm>
#include <chrono>
#include <string>

#include "common/error.h"
#include "runtime/crowd.h"

namespace mp {

void Crowd::check_pose_subset(const std::vector<std::int32_t>& ks) const {
  std::vector<std::uint8_t> seen(static_cast<size_t>(characters()), 0);
  for (size_t r = 0; r < ks.size(); ++r) {
    const std::int32_t k = ks[r];
    require(k >= 0 && k < characters(), "step: poses_for[" + std::to_string(r) + "] = " + std::to_string(k) +
                                            " is not a character (the crowd has " + std::to_string(characters()) +
                                            ", indices 0 to " + std::to_string(characters() - 1) + ")");
    require(!seen[static_cast<size_t>(k)], "step: poses_for lists character " + std::to_string(k) +
                                               " twice (each character once)");
    seen[static_cast<size_t>(k)] = 1;
  }
}

bool Crowd::world_changes_while_planning() const {
  // Planning empties cells whose painting waited for them to be vacated,
  // and drops retired prop slots nobody is inside any more: synthesis reads
  // the World, so it must not run meanwhile.
  if (world_.has_pending_empty()) return true;
  for (int si = 0; si < world_.slot_count(); ++si)
    if (world_.slot(si).retired && !world_.slot(si).dead) return true;
  return false;
}

void Crowd::begin_synthesis(std::int64_t t0, int frames, float* rotations, float* root_positions,
                            const std::vector<std::int32_t>* ks) {
  posing_ = rotations || root_positions || params_.measure;
  const int rows = !posing_ ? 0 : ks ? static_cast<int>(ks->size()) : characters();
  const std::int32_t* list = ks ? ks->data() : nullptr;
  // Each posed character's window starts with the segment it plays at t0;
  // the pipeline appends what planning commits.
  for (int r = 0; r < rows; ++r) {
    auto& w = window_[static_cast<size_t>(list ? list[r] : r)];
    w.clear();
    w.push_back(chars_[static_cast<size_t>(list ? list[r] : r)].seg);
  }
  pipeline_.begin(*synth_, world_, window_, list, rows, characters(), t0, frames, rotations, root_positions,
                  params_.threads, !world_changes_while_planning());
}

void Crowd::end_synthesis(const std::vector<std::int32_t>* ks) {
  if (!posing_) {
    synth_->restart();
    return;
  }
  const SynthesisStats p = pipeline_.finish();
  stats_.output.merge(p.all);
  stats_.output_props.merge(p.props);
  stats_.unlocked.merge(p.unlocked);
  for (int i = 0; i < 3; ++i) {
    stats_.output_kind[i].merge(p.kind[i]);
    stats_.unlocked_kind[i].merge(p.unlocked_kind[i]);
  }
  stats_.jumps += p.jumps;
  stats_.locked_leg_frames += p.locked_leg_frames;
  if (!ks) return;
  for (int k = 0; k < characters(); ++k)
    if (!pipeline_.posed(k)) {
      synth_->restart(k);
      if (window_[static_cast<size_t>(k)].capacity()) std::vector<Segment>().swap(window_[static_cast<size_t>(k)]);
    }
}

void Crowd::step(int frames, float* rotations, float* root_positions, const std::vector<std::int32_t>* poses_for) {
  require(frames >= 0, "step: frames must be >= 0");
  if (poses_for) check_pose_subset(*poses_for);
  const auto t_begin = std::chrono::steady_clock::now();
  const std::int64_t t0 = t_;
  step_t0_ = t0;
  // A segment started at the step's first frame (the spawn's) is a junction of this step.
  if (frames > 0)
    for (const Character& ch : chars_)
      if (ch.seg.start >= t0) ++stats_.junctions;
  begin_synthesis(t0, frames, rotations, root_positions, poses_for);
  try {
    for (int f = 0; f < frames; ++f) {
      plan_frame(t0 + f);
      if (posing_) pipeline_.planned(f);
    }
  } catch (...) {
    pipeline_.abort();
    throw;
  }
  const auto t_planned = std::chrono::steady_clock::now();
  end_synthesis(poses_for);
  t_ = t0 + frames;
  const auto t_end = std::chrono::steady_clock::now();
  stats_.frames += frames;
  stats_.character_frames += static_cast<std::int64_t>(frames) * characters();
  stats_.planning_seconds += std::chrono::duration<double>(t_planned - t_begin).count();
  stats_.synthesis_seconds += std::chrono::duration<double>(t_end - t_planned).count();
  stats_.seconds += std::chrono::duration<double>(t_end - t_begin).count();
}

}  // namespace mp
