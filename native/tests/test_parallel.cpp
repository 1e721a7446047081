// common/parallel: the thread-count rule, chunk bounds, the fork-join's
// results and exception order for 1..N threads, and the ThreadPool (reuse
// over many jobs, re-entrancy refused, destruction while idle).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

#include "check.h"
#include "common/error.h"
#include "common/parallel.h"

using namespace mp;

namespace {

constexpr int kMostThreads = 9;

// A value per index that no two indices share and a wrong index would show.
std::uint64_t mixed(std::size_t i) {
  std::uint64_t x = i * 0x9E3779B97F4A7C15ull + 12345;
  x ^= x >> 29;
  return x * 0xBF58476D1CE4E5B9ull;
}

// The message of what run() threw ("" when nothing).
template <class F>
std::string thrown_by(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(thread_count_takes_the_request_else_the_hardware_within_the_clamp) {
  const int hw = std::clamp(static_cast<int>(std::thread::hardware_concurrency()), 1, kMaxThreads);
  CHECK(thread_count(1) == 1);
  CHECK(thread_count(3) == 3);
  CHECK(thread_count(0) == hw);
  CHECK(thread_count(-5) == hw);
  CHECK(thread_count(kMaxThreads) == kMaxThreads);
  CHECK(thread_count(kMaxThreads + 1) == kMaxThreads);
  CHECK(thread_count(1 << 30) == kMaxThreads);
  ThreadPool big(1 << 30);
  CHECK(big.threads() <= kMaxThreads);
}

TEST(chunk_bounds_cover_the_range_in_near_equal_pieces) {
  for (std::size_t n : {0u, 1u, 2u, 7u, 64u, 1000u, 1001u}) {
    for (int chunks = 1; chunks <= 17; ++chunks) {
      CHECK(chunk_begin(n, chunks, 0) == 0);
      CHECK(chunk_begin(n, chunks, chunks) == n);
      for (int c = 0; c < chunks; ++c) {
        const std::size_t size = chunk_begin(n, chunks, c + 1) - chunk_begin(n, chunks, c);
        CHECK(size == n / chunks || size == n / chunks + 1);
        // The larger pieces come first, so the bounds never go down.
        if (c > 0) CHECK(size <= chunk_begin(n, chunks, c) - chunk_begin(n, chunks, c - 1));
      }
    }
  }
}

TEST(parallel_chunks_give_the_same_result_for_every_thread_count) {
  const std::size_t n = 100003;
  std::vector<std::uint64_t> want(n);
  for (std::size_t i = 0; i < n; ++i) want[i] = mixed(i);
  for (int threads = 1; threads <= kMostThreads; ++threads) {
    std::vector<std::uint64_t> got(n, 0);
    std::vector<int> runs(static_cast<std::size_t>(threads), 0);
    parallel_chunks(n, threads, [&](int c, std::size_t b, std::size_t e) {
      ++runs[static_cast<std::size_t>(c)];
      for (std::size_t i = b; i < e; ++i) got[i] = mixed(i);
    });
    CHECK(got == want);
    CHECK(std::all_of(runs.begin(), runs.end(), [](int r) { return r == 1; }));
  }
}

TEST(the_lowest_failed_task_is_rethrown_for_every_thread_count) {
  // Tasks 5, 11 and 30 throw; 5 is slow, so on threads the others throw
  // first. Every thread count reports task 5, as one thread in order would,
  // and every task before it ran exactly once.
  for (int threads = 1; threads <= kMostThreads; ++threads) {
    for (int round = 0; round < 20; ++round) {
      std::vector<std::atomic<int>> ran(40);
      const std::string what = thrown_by([&] {
        parallel_tasks(threads, 40, [&](int task, int worker) {
          if (worker < 0 || worker >= threads) throw std::logic_error("bad worker");
          ++ran[static_cast<std::size_t>(task)];
          if (task == 5) {
            std::this_thread::sleep_for(std::chrono::microseconds(200));
            fail("task 5 failed");
          }
          if (task == 11 || task == 30) throw std::runtime_error("task " + std::to_string(task) + " failed");
        });
      });
      CHECK(what == "task 5 failed");
      for (int t = 0; t <= 5; ++t) CHECK(ran[static_cast<std::size_t>(t)] == 1);
      for (int t = 6; t < 40; ++t) CHECK(ran[static_cast<std::size_t>(t)] <= 1);
    }
  }
}

TEST(the_exception_keeps_its_type) {
  ThreadPool pool(3);
  bool caught = false;
  try {
    pool.run(8, [](int task, int) {
      if (task == 2) fail("two");
    });
  } catch (const Error& e) {
    caught = std::string(e.what()) == "two";
  }
  CHECK(caught);
}

TEST(a_pool_runs_many_jobs_and_every_task_once) {
  for (int threads = 1; threads <= 4; ++threads) {
    ThreadPool pool(threads);
    CHECK(pool.threads() == threads);
    for (int job = 0; job < 3000; ++job) {
      const int tasks = job % 37;  // 0 and 1 included: no work, work on the caller alone
      std::vector<int> ran(static_cast<std::size_t>(tasks), 0);
      std::atomic<int> bad_worker{0};
      pool.run(tasks, [&](int task, int worker) {
        if (worker < 0 || worker >= pool.threads()) ++bad_worker;
        ++ran[static_cast<std::size_t>(task)];
      });
      CHECK(bad_worker == 0);
      CHECK(std::all_of(ran.begin(), ran.end(), [](int r) { return r == 1; }));
    }
  }
}

TEST(a_pool_is_usable_after_a_job_that_threw) {
  ThreadPool pool(4);
  for (int job = 0; job < 200; ++job) {
    CHECK(thrown_by([&] {
            pool.run(16, [&](int task, int) {
              if (task == job % 16) throw std::runtime_error("failed " + std::to_string(task));
            });
          }) == "failed " + std::to_string(job % 16));
    std::atomic<int> sum{0};
    pool.run(16, [&](int task, int) { sum += task; });
    CHECK(sum == 120);
  }
}

TEST(a_task_may_not_run_a_job_on_its_own_pool) {
  ThreadPool pool(2);
  CHECK_THROWS(pool.run(4, [&](int, int) { pool.run(2, [](int, int) {}); }), "called while the pool runs a job");
  std::atomic<int> n{0};
  pool.run(4, [&](int, int) { ++n; });
  CHECK(n == 4);
}

TEST(pools_are_destroyed_idle_fresh_and_after_work) {
  for (int i = 0; i < 50; ++i) {
    ThreadPool fresh(4);  // never ran a job
  }
  for (int i = 0; i < 50; ++i) {
    ThreadPool used(3);
    std::atomic<int> n{0};
    used.run(6, [&](int, int) { ++n; });
    CHECK(n == 6);
    if (i % 10 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(2));  // workers parked again
  }
}

TEST(parallel_chunks_on_a_kept_pool_match_the_serial_sum) {
  ThreadPool pool(4);
  const std::size_t n = 5000;
  for (int chunks = 1; chunks <= 12; ++chunks) {
    std::vector<std::uint64_t> part(static_cast<std::size_t>(chunks), 0);
    parallel_chunks(pool, n, chunks, [&](int c, std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) part[static_cast<std::size_t>(c)] += mixed(i);
    });
    std::uint64_t got = 0, want = 0;
    for (std::uint64_t p : part) got += p;
    for (std::size_t i = 0; i < n; ++i) want += mixed(i);
    CHECK(got == want);
  }
}

TEST(a_pool_in_a_forked_child_runs_its_jobs_on_the_calling_thread) {
  // The child has none of the parent's workers: waking them would wait for
  // ever (the alarm ends the child then, and the test fails).
  ThreadPool pool(3);
  pool.run(6, [](int, int) {});
  const pid_t child = ::fork();
  if (child == 0) {
    ::alarm(20);
    std::vector<int> ran(50, 0);
    bool caller_only = true;
    pool.run(50, [&](int task, int worker) {
      ++ran[static_cast<std::size_t>(task)];
      caller_only = caller_only && worker == 0;
    });
    const bool once = std::all_of(ran.begin(), ran.end(), [](int r) { return r == 1; });
    const bool error_ok = thrown_by([&] {
      pool.run(9, [](int task, int) {
        if (task >= 4) throw std::runtime_error("task " + std::to_string(task));
      });
    }) == "task 4";
    ::_exit(once && caller_only && error_ok ? 0 : 1);
  }
  int status = -1;
  CHECK(child > 0 && ::waitpid(child, &status, 0) == child);
  CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  std::atomic<int> n{0};
  pool.run(6, [&](int, int) { ++n; });  // the parent's pool is untouched
  CHECK(n == 6);
}
