// Synthesis overlapped with planning (crowd_pipeline.h says why the output
// does not depend on it).
#include "runtime/crowd_pipeline.h"

#include <algorithm>

namespace mp {

namespace {

// Blocks per step when synthesis overlaps planning: the workers wait for
// the first block only, and each block ends in a short wait for the slowest
// chunk of it.
constexpr int kOverlapBlocks = 8;

}  // namespace

void SynthesisPipeline::begin(PoseSynthesis& synth, const World& w, std::vector<std::vector<CrowdSegment>>& window,
                              const std::int32_t* ks, int rows, int characters, std::int64_t t0, int frames,
                              float* rotations, float* roots, int threads, bool overlap) {
  abort();
  synth_ = &synth;
  world_ = &w;
  window_ = &window;
  ks_ = ks;
  rows_ = rows;
  frames_ = frames;
  t0_ = t0;
  rotations_ = rotations;
  roots_ = roots;
  threads_ = std::max(1, std::min(threads, (rows + kChunkRows - 1) / kChunkRows));
  overlap = overlap && threads_ > 1 && frames > 1;
  block_ = overlap ? std::max(1, (frames + kOverlapBlocks - 1) / kOverlapBlocks) : std::max(1, frames);
  blocks_ = frames > 0 ? (frames + block_ - 1) / block_ : 0;
  chunks_ = (rows + kChunkRows - 1) / kChunkRows;
  row_of_.assign(static_cast<size_t>(characters), -1);
  for (int r = 0; r < rows; ++r) row_of_[static_cast<size_t>(ks ? ks[r] : r)] = r;
  const size_t lists = static_cast<size_t>(blocks_) * static_cast<size_t>(chunks_);
  if (pending_.size() < lists) pending_.resize(lists);
  for (auto& p : pending_) p.clear();
  stats_.assign(static_cast<size_t>(threads_), SynthesisStats{});
  published_ = 0;
  claimed_.assign(static_cast<size_t>(blocks_), 0);
  done_.assign(static_cast<size_t>(blocks_), 0);
  aborted_ = false;
  if (overlap) start_workers(1);
}

void SynthesisPipeline::start_workers(int from) {
  for (int slot = from; slot < threads_; ++slot) workers_.emplace_back(&SynthesisPipeline::work, this, slot);
}

void SynthesisPipeline::planned(int f) {
  const int complete = f + 1 == frames_ ? blocks_ : (f + 1) / block_;
  if (complete <= published_) return;
  {
    std::lock_guard<std::mutex> lock(mu_);
    published_ = complete;
  }
  cv_.notify_all();
}

int SynthesisPipeline::claim(int b) {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait(lock, [&] { return aborted_ || published_ > b; });
  if (aborted_ || claimed_[static_cast<size_t>(b)] == chunks_) return -1;
  return claimed_[static_cast<size_t>(b)]++;
}

void SynthesisPipeline::synthesize_chunk(int b, int c, SynthesisStats& stats) {
  // The chunk's characters are this thread's alone until the block ends.
  for (const Pending& p : pending_[static_cast<size_t>(b) * static_cast<size_t>(chunks_) + static_cast<size_t>(c)])
    (*window_)[static_cast<size_t>(p.k)].push_back(p.seg);
  const int r0 = c * kChunkRows, r1 = std::min(rows_, r0 + kChunkRows);
  const int f0 = b * block_, f1 = std::min(frames_, f0 + block_);
  synth_->run(*world_, *window_, ks_, r0, r1, t0_, frames_, f0, f1, rotations_, roots_, stats);
}

void SynthesisPipeline::work(int slot) {
  SynthesisStats& stats = stats_[static_cast<size_t>(slot)];
  for (int b = 0; b < blocks_; ++b) {
    for (int c = claim(b); c >= 0; c = claim(b)) {
      synthesize_chunk(b, c, stats);
      std::lock_guard<std::mutex> lock(mu_);
      if (++done_[static_cast<size_t>(b)] == chunks_) cv_.notify_all();
    }
    // Block b + 1 of a chunk may go to another thread: b must be finished first.
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait(lock, [&] { return aborted_ || done_[static_cast<size_t>(b)] == chunks_; });
    if (aborted_) return;
  }
}

SynthesisStats SynthesisPipeline::finish() {
  planned(frames_ - 1);
  if (workers_.empty()) start_workers(1);
  work(0);
  for (auto& th : workers_) th.join();
  workers_.clear();
  SynthesisStats total;
  for (const SynthesisStats& s : stats_) total.merge(s);
  return total;
}

void SynthesisPipeline::abort() noexcept {
  {
    std::lock_guard<std::mutex> lock(mu_);
    aborted_ = true;
  }
  cv_.notify_all();
  for (auto& th : workers_) th.join();
  workers_.clear();
}

std::size_t SynthesisPipeline::held_bytes() const {
  std::size_t bytes = row_of_.capacity() * sizeof(std::int32_t) + pending_.capacity() * sizeof(pending_[0]);
  for (const auto& p : pending_) bytes += p.capacity() * sizeof(Pending);
  return bytes;
}

}  // namespace mp
