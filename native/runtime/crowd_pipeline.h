#pragma once
// Pose synthesis of one Crowd::step overlapped with its planning
// (docs/runtime.md, "Threads"). Planning stays sequential on the calling
// thread; the step's frames are cut into blocks, and as soon as a block is
// planned, worker threads synthesise it for the posed characters while the
// next block is planned. When planning is done, the calling thread joins
// the synthesis. Without overlap (one thread, or a World that planning may
// change), all frames are one block, synthesised after planning.
//
// Output is bit for bit the same whatever the threads, the blocks or the
// overlap: a character's frames are synthesised in order from its own
// state (blocks are finished by all threads before the next starts), each
// reads only segments committed before its block was published, and the
// statistics are exact sums.
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

#include "runtime/crowd_avoidance.h"
#include "runtime/crowd_synthesis.h"
#include "runtime/world.h"

namespace mp {

class SynthesisPipeline {
 public:
  SynthesisPipeline() = default;
  SynthesisPipeline(const SynthesisPipeline&) = delete;
  SynthesisPipeline& operator=(const SynthesisPipeline&) = delete;
  ~SynthesisPipeline() { abort(); }

  // One step: `rows` posed characters (row r = ks[r], ks null: character r)
  // out of `characters`, over frames [t0, t0 + frames). window[k] of each
  // posed k holds its segment at t0; the pipeline appends the segments
  // record()ed for it, on the thread that synthesises it. overlap: workers
  // start now (threads - 1 of them); otherwise at finish().
  void begin(PoseSynthesis& synth, const World& w, std::vector<std::vector<CrowdSegment>>& window,
             const std::int32_t* ks, int rows, int characters, std::int64_t t0, int frames, float* rotations,
             float* roots, int threads, bool overlap);
  bool posed(int k) const { return row_of_[static_cast<size_t>(k)] >= 0; }
  // Character k committed segment s at step frame f (planning thread only; k posed).
  void record(int k, const CrowdSegment& s, int f) {
    const int c = row_of_[static_cast<size_t>(k)] / kChunkRows;
    pending_[static_cast<size_t>(f / block_ * chunks_ + c)].push_back({k, s});
  }
  // Step frames [0, f] are planned: publishes the blocks they complete.
  void planned(int f);
  // The calling thread synthesises what is left with the workers; returns
  // the statistics once every worker has ended.
  SynthesisStats finish();
  // Stops and joins the workers (planning threw); the step's output is undefined.
  void abort() noexcept;
  std::size_t held_bytes() const;

 private:
  struct Pending {
    std::int32_t k;
    CrowdSegment seg;
  };
  static constexpr int kChunkRows = 64;  // rows claimed at once: small for balance, large against locking
  void start_workers(int from);
  void work(int slot);
  // Next unclaimed chunk of block b, -1 when all are claimed (waits until b is published).
  int claim(int b);
  void synthesize_chunk(int b, int c, SynthesisStats& stats);

  PoseSynthesis* synth_ = nullptr;
  const World* world_ = nullptr;
  std::vector<std::vector<CrowdSegment>>* window_ = nullptr;
  const std::int32_t* ks_ = nullptr;
  std::vector<std::int32_t> row_of_;  // per character: its row this step, -1 not posed
  int rows_ = 0, frames_ = 0, block_ = 1, blocks_ = 0, chunks_ = 0, threads_ = 1;
  std::int64_t t0_ = 0;
  float* rotations_ = nullptr;
  float* roots_ = nullptr;
  std::vector<std::vector<Pending>> pending_;  // blocks x chunks: segments committed there (capacity kept)
  std::vector<SynthesisStats> stats_;          // per thread slot (0 = the calling thread)
  std::vector<std::thread> workers_;
  std::mutex mu_;
  std::condition_variable cv_;
  int published_ = 0;                          // blocks planned (mu_)
  std::vector<int> claimed_, done_;            // per block: chunks handed out / finished (mu_)
  bool aborted_ = false;                       // (mu_)
};

}  // namespace mp
