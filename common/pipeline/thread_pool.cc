#include "common/pipeline/thread_pool.h"

#include <algorithm>
#include <atomic>
#include <mutex>
#include <thread>
#include <vector>

namespace lodge::pipeline {

int ResolveThreads(int threads) {
  if (threads > 0) return threads;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

ThreadSplit SplitThreads(int threads, int windows) {
  ThreadSplit s;
  s.windows = std::max(1, std::min(threads, windows));
  s.per_window = std::max(1, threads / s.windows);
  return s;
}

Status ParallelFor(int num_tasks, int threads, const std::function<Status(int, int)>& fn) {
  threads = std::max(1, std::min(ResolveThreads(threads), num_tasks));
  std::atomic<int> next{0};
  std::atomic<bool> failed{false};
  std::mutex mu;
  Status first_error;
  auto work = [&](int worker) {
    for (;;) {
      if (failed.load()) return;
      const int task = next.fetch_add(1);
      if (task >= num_tasks) return;
      Status s = fn(task, worker);
      if (!s.ok()) {
        std::lock_guard<std::mutex> lock(mu);
        if (!failed.exchange(true)) first_error = std::move(s);
        return;
      }
    }
  };
  std::vector<std::thread> pool;
  for (int w = 1; w < threads; ++w) pool.emplace_back(work, w);
  work(0);
  for (auto& t : pool) t.join();
  return first_error;
}

}  // namespace lodge::pipeline
