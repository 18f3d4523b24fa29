// A small work-sharing loop for per-frame and per-pair stages.
#pragma once

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include "io/progress.h"

namespace aerograsp {

// `requested` threads, or all cores when 0.
inline int ThreadCount(int requested) {
  return requested > 0 ? requested
                       : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

// Runs fn(i, worker) for i in [0, n) on `threads` workers (worker in [0, threads)). Progress
// advances under a lock and a cancel is checked before each item. The first exception thrown by
// any worker stops the others and is rethrown here.
template <typename Fn>
void ParallelFor(size_t n, int threads, Progress* progress, Fn fn) {
  std::atomic<size_t> next{0}, done{0};
  std::mutex mutex;
  std::exception_ptr error;
  auto worker = [&](int id) {
    for (size_t i; (i = next.fetch_add(1)) < n;) {
      try {
        {
          std::lock_guard<std::mutex> lock(mutex);
          if (error) return;
        }
        CheckCancelled(progress);
        fn(i, id);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex);
        if (!error) error = std::current_exception();
        return;
      }
      std::lock_guard<std::mutex> lock(mutex);
      Advance(progress, done.fetch_add(1) + 1);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::min<int>(threads, static_cast<int>(n)); ++t)
    pool.emplace_back(worker, t);
  worker(0);
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace aerograsp
