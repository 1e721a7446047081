// Crowd::step: planning of every frame (crowd.cpp, phase 1), then pose
// synthesis (crowd_synthesis.h, phase 2) on the crowd's threads.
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

void Crowd::begin_synthesis(float* rotations, float* root_positions,
                            const std::vector<std::int32_t>* ks) {
  posing_ = rotations || root_positions || params_.measure;
  posed_.clear();
  if (posing_ && ks) {
    posed_.assign(static_cast<size_t>(characters()), 0);
    for (std::int32_t k : *ks) posed_[static_cast<size_t>(k)] = 1;
  }
  // Each posed character's window starts with the segment it plays at t0;
  // planning appends what it commits (only posed characters keep windows).
  auto start = [&](int k) {
    auto& w = window_[static_cast<size_t>(k)];
    w.clear();
    w.push_back(chars_[static_cast<size_t>(k)].seg);
  };
  if (!posing_) return;
  if (ks)
    for (std::int32_t k : *ks) start(k);
  else
    for (int k = 0; k < characters(); ++k) start(k);
}

namespace {

// Rows synthesised at a time: the threads take the next chunk when done
// with theirs (ThreadPool::run), so a thread the machine holds back does
// less of the work.
constexpr int kSynthesisChunk = 64;

}  // namespace

void Crowd::synthesize(std::int64_t t0, int frames, float* rotations, float* root_positions,
                       const std::vector<std::int32_t>* ks) {
  // Chunks of rows over `threads` threads; statistics are exact sums
  // (integer histograms), so the totals do not depend on who did which chunk.
  const int rows = ks ? static_cast<int>(ks->size()) : characters();
  const std::int32_t* list = ks ? ks->data() : nullptr;
  const int chunks = (rows + kSynthesisChunk - 1) / kSynthesisChunk;
  // One thread: no pool. Else the crowd's pool, its workers' statistics apart.
  ThreadPool* threads = std::min(params_.threads, chunks) > 1 ? &pool() : nullptr;
  std::vector<SynthesisStats> part(static_cast<size_t>(threads ? threads->threads() : 1));
  auto run = [&](int c, int w) {
    const int r0 = c * kSynthesisChunk, r1 = std::min(rows, r0 + kSynthesisChunk);
    synth_->run(world_, window_, list, r0, r1, t0, frames, rotations, root_positions, part[static_cast<size_t>(w)]);
  };
  if (threads)
    threads->run(chunks, run);
  else
    for (int c = 0; c < chunks; ++c) run(c, 0);
  for (const SynthesisStats& p : part) {
    stats_.output.merge(p.all);
    stats_.output_props.merge(p.props);
    stats_.unlocked.merge(p.unlocked);
    for (int i = 0; i < kMotionKinds; ++i) {
      stats_.output_kind[i].merge(p.kind[i]);
      stats_.unlocked_kind[i].merge(p.unlocked_kind[i]);
    }
    stats_.jumps += p.jumps;
    stats_.locked_leg_frames += p.locked_leg_frames;
  }
  if (!ks) return;
  for (int k = 0; k < characters(); ++k)
    if (!posed_[static_cast<size_t>(k)]) {
      synth_->restart(k);
      if (window_[static_cast<size_t>(k)].capacity()) std::vector<Segment>().swap(window_[static_cast<size_t>(k)]);
    }
}

ThreadPool& Crowd::pool() {
  if (!pool_) pool_ = std::make_unique<ThreadPool>(params_.threads);
  return *pool_;
}

void Crowd::step(int frames, float* rotations, float* root_positions, const std::vector<std::int32_t>* poses_for) {
  require(frames >= 0, "step: frames must be >= 0");
  if (poses_for) check_pose_subset(*poses_for);
  const auto t_begin = std::chrono::steady_clock::now();
  const std::int64_t t0 = t_;
  // A segment started at the step's first frame (the spawn's) is a junction
  // of this step; plan_frame counts the ones committed in it.
  if (frames > 0)
    for (const Character& ch : chars_)
      if (ch.seg.start >= t0) ++stats_.junctions;
  begin_synthesis(rotations, root_positions, poses_for);
  for (int f = 0; f < frames; ++f) plan_frame(t0 + f);
  const auto t_planned = std::chrono::steady_clock::now();
  if (posing_) {
    synthesize(t0, frames, rotations, root_positions, poses_for);
  } else {
    synth_->restart();
    for (auto& w : window_) std::vector<Segment>().swap(w);
  }
  t_ = t0 + frames;
  const auto t_end = std::chrono::steady_clock::now();
  stats_.frames += frames;
  stats_.character_frames += static_cast<std::int64_t>(frames) * characters();
  stats_.planning_seconds += std::chrono::duration<double>(t_planned - t_begin).count();
  stats_.synthesis_seconds += std::chrono::duration<double>(t_end - t_planned).count();
  stats_.seconds += std::chrono::duration<double>(t_end - t_begin).count();
}

}  // namespace mp
