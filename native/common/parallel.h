#pragma once
// Where the core's threads come from (docs/architecture.md, "Threads"): one
// rule for how many, one way to cut a range into chunks, and one fork-join,
// either on a ThreadPool its owner keeps (the Crowd keeps one across steps)
// or on a pool made for one call (the offline builds, which run once).
//
// Determinism: work is handed out as numbered tasks; a body that writes only
// what its task owns gives the same bytes whatever the thread count and
// whichever thread ran which task. An exception in a task is carried to the
// caller: of the tasks that threw, the one with the lowest number wins (the
// one a single thread running the tasks in order would have met first), and
// tasks numbered above a failed one may be skipped.
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>
#include <type_traits>
#include <vector>

namespace mp {

// At most this many threads in one pool [Limit: 1..256]: bounds what a bad
// `threads` value can start, above any machine the core is meant for.
constexpr int kMaxThreads = 256;

// Threads for a `threads` setting: `requested` when > 0, else every hardware
// thread (at least 1); clamped to [1, kMaxThreads].
int thread_count(int requested);

// Start of chunk c of `chunks` near-equal contiguous chunks of [0, n), fixed
// by n and chunks alone (chunk c is [chunk_begin(c), chunk_begin(c + 1))).
inline std::size_t chunk_begin(std::size_t n, int chunks, int c) {
  const std::size_t k = static_cast<std::size_t>(chunks), i = static_cast<std::size_t>(c);
  return n / k * i + (n % k < i ? n % k : i);
}

// A fixed set of worker threads, owned by its user (there is no process-wide
// pool), parked on a condition variable between jobs and joined by the
// destructor. run() is a fork-join: the calling thread works too (worker 0)
// and it returns when every task is done. One job at a time: run() from a
// task of the same pool fails (mp::Error) instead of deadlocking. In a
// process forked from the owner's (Python's multiprocessing) the workers do
// not exist: there run() does every task on the calling thread.
class ThreadPool {
 public:
  // `threads` in all, the calling thread included (clamped to [1,
  // kMaxThreads]); threads - 1 workers start here. A worker the system
  // refuses to start is left out: the pool then has fewer threads (the
  // results are the same, only slower).
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  // Threads that run tasks, the caller's included: workers are numbered
  // [0, threads()), 0 being the thread that calls run().
  int threads() const { return static_cast<int>(workers_.size()) + 1; }

  // body(task, worker) for every task in [0, tasks), tasks taken in
  // increasing order by whichever thread is free; rethrows the exception of
  // the lowest-numbered task that threw.
  template <class Body>
  void run(int tasks, Body&& body) {
    using B = std::remove_reference_t<Body>;
    run_job(tasks, [](void* b, int task, int worker) { (*static_cast<B*>(b))(task, worker); },
            const_cast<void*>(static_cast<const void*>(std::addressof(body))));
  }

 private:
  using Thunk = void (*)(void*, int, int);
  void run_job(int tasks, Thunk thunk, void* body);
  void take_tasks(int worker);
  void park(int worker);
  bool forked() const;  // this is a child process forked after the workers started

  std::vector<std::thread> workers_;
  long owner_process_ = 0;  // the process the workers run in
  std::mutex mutex_;
  std::condition_variable wake_;  // a job was posted, or the pool is closing
  std::condition_variable done_;  // the last worker left the job
  std::uint64_t job_ = 0;         // number of the posted job (workers wait for a new one)
  int busy_ = 0;                  // workers still in the job
  bool running_ = false, closing_ = false;
  // The job (written before it is posted, read by the workers after).
  Thunk thunk_ = nullptr;
  void* body_ = nullptr;
  int tasks_ = 0;
  std::atomic<std::int64_t> next_{0};         // next task to take
  std::atomic<int> failed_{0};                // lowest task that threw so far (tasks_ when none)
  std::exception_ptr error_;                  // its exception (under mutex_)
};

// body(chunk, begin, end) for `chunks` chunks of [0, n) (chunk_begin) on `pool`.
template <class Body>
void parallel_chunks(ThreadPool& pool, std::size_t n, int chunks, Body&& body) {
  chunks = chunks < 1 ? 1 : chunks;
  pool.run(chunks, [&](int c, int) { body(c, chunk_begin(n, chunks, c), chunk_begin(n, chunks, c + 1)); });
}

// The same on a pool of min(chunks, kMaxThreads) threads made for this call.
template <class Body>
void parallel_chunks(std::size_t n, int chunks, Body&& body) {
  ThreadPool pool(chunks);
  parallel_chunks(pool, n, chunks, body);
}

// body(task, worker) for [0, tasks) on a pool of `threads` threads (no more
// than there are tasks) made for this call; worker < threads.
template <class Body>
void parallel_tasks(int threads, int tasks, Body&& body) {
  ThreadPool pool(threads < tasks ? threads : tasks);
  pool.run(tasks, body);
}

}  // namespace mp
