#include "common/parallel.h"

#include <algorithm>
#include <system_error>

#include <unistd.h>

#include "common/error.h"

namespace mp {

int thread_count(int requested) {
  const int n = requested > 0 ? requested : static_cast<int>(std::thread::hardware_concurrency());
  return std::clamp(n, 1, kMaxThreads);
}

ThreadPool::ThreadPool(int threads) : owner_process_(static_cast<long>(::getpid())) {
  const int n = std::clamp(threads, 1, kMaxThreads);
  workers_.reserve(static_cast<std::size_t>(n - 1));
  try {
    for (int w = 1; w < n; ++w) workers_.emplace_back([this, w] { park(w); });
  } catch (const std::system_error&) {  // no thread to spare: the rest runs on fewer
  }
}

bool ThreadPool::forked() const { return static_cast<long>(::getpid()) != owner_process_; }

ThreadPool::~ThreadPool() {
  if (forked()) {  // the workers were not copied into this process: nothing to wake or join
    for (std::thread& t : workers_) t.detach();
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closing_ = true;
  }
  wake_.notify_all();
  for (std::thread& t : workers_) t.join();
}

// A worker's life: wait for a job it has not seen, take its tasks, report.
void ThreadPool::park(int worker) {
  std::uint64_t seen = 0;
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    wake_.wait(lock, [&] { return closing_ || job_ != seen; });
    if (closing_) return;
    seen = job_;
    lock.unlock();
    take_tasks(worker);
    lock.lock();
    if (--busy_ == 0) done_.notify_one();
  }
}

void ThreadPool::take_tasks(int worker) {
  for (;;) {
    const std::int64_t task = next_.fetch_add(1, std::memory_order_relaxed);
    if (task >= tasks_) return;
    const int t = static_cast<int>(task);
    if (t > failed_.load(std::memory_order_relaxed)) continue;  // a lower task failed: not needed
    try {
      thunk_(body_, t, worker);
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (t < failed_.load(std::memory_order_relaxed)) {
        failed_.store(t, std::memory_order_relaxed);
        error_ = std::current_exception();
      }
    }
  }
}

void ThreadPool::run_job(int tasks, Thunk thunk, void* body) {
  if (tasks <= 0) return;
  if (forked()) {  // in order here, without the mutex (a worker may have held it at the fork)
    for (int t = 0; t < tasks; ++t) thunk(body, t, 0);
    return;
  }
  // One task, or no workers: this thread alone, without waking anybody.
  const bool shared = tasks > 1 && !workers_.empty();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    require(!running_, "ThreadPool::run: called while the pool runs a job (a task may not run a job on its own pool)");
    running_ = true;
    thunk_ = thunk;
    body_ = body;
    tasks_ = tasks;
    next_.store(0, std::memory_order_relaxed);
    failed_.store(tasks, std::memory_order_relaxed);
    error_ = nullptr;
    if (shared) {
      busy_ = static_cast<int>(workers_.size());
      ++job_;
    }
  }
  if (shared) wake_.notify_all();
  take_tasks(0);
  std::unique_lock<std::mutex> lock(mutex_);
  if (shared) done_.wait(lock, [&] { return busy_ == 0; });
  running_ = false;
  std::exception_ptr error = std::move(error_);
  error_ = nullptr;
  lock.unlock();
  if (error) std::rethrow_exception(error);
}

}  // namespace mp
