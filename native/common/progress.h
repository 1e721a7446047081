#pragma once
// Progress and cancellation reach long-running core work through this small
// interface (as Recast's rcContext does): the CLI draws a terminal bar, the
// Blender add-on drives its progress bar, tests pass nothing.
#include <atomic>
#include <string>

namespace mp {

class Progress {
 public:
  virtual ~Progress() = default;
  // `fraction` in [0, 1] of the current stage; called from the working thread.
  virtual void report(const std::string& stage, double fraction) = 0;
  // Polled between work items; returning true makes the work throw mp::Cancelled.
  virtual bool cancelled() const { return false; }
};

// Thrown when Progress::cancelled() asked to stop; nothing is left half-written.
class Cancelled : public std::exception {
 public:
  const char* what() const noexcept override { return "cancelled by the user"; }
};

// Safe to call with nullptr.
inline void report_progress(Progress* progress, const std::string& stage, double fraction) {
  if (progress) progress->report(stage, fraction);
}
inline void check_cancelled(const Progress* progress) {
  if (progress && progress->cancelled()) throw Cancelled();
}

}  // namespace mp
