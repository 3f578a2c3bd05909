#include "common/base/parallel_for.h"

#include <algorithm>
#include <atomic>
#include <exception>
#include <string>
#include <thread>
#include <vector>

namespace lodge {

int ResolveThreads(int threads) {
  if (threads > 0) return threads;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

Status ParallelFor(int num_tasks, int threads, const std::function<Status(int, int)>& fn) {
  if (num_tasks <= 0) return OkStatus();
  threads = std::max(1, std::min(ResolveThreads(threads), num_tasks));
  std::vector<Status> errors(static_cast<size_t>(num_tasks));
  std::atomic<int> next{0};
  std::atomic<bool> failed{false};
  auto work = [&](int worker) {
    while (!failed.load()) {
      const int task = next.fetch_add(1);
      if (task >= num_tasks) return;
      Status& s = errors[static_cast<size_t>(task)];
      try {
        s = fn(task, worker);
      } catch (const std::exception& e) {
        s = InternalError(std::string("unexpected exception: ") + e.what());
      } catch (...) {
        s = InternalError("unexpected exception");
      }
      if (!s.ok()) failed = true;
    }
  };
  {
    std::vector<std::jthread> pool;
    for (int w = 1; w < threads; ++w) pool.emplace_back(work, w);
    work(0);
  }
  for (const Status& s : errors) {
    if (!s.ok()) return s;
  }
  return OkStatus();
}

void ParallelRanges(int64_t n, int parts, const std::function<void(int, int64_t, int64_t)>& fn) {
  parts = std::max(1, parts);
  auto begin = [&](int p) { return n * p / parts; };
  std::vector<std::jthread> pool;
  for (int p = 1; p < parts; ++p) pool.emplace_back(fn, p, begin(p), begin(p + 1));
  fn(0, 0, begin(1));
}

}  // namespace lodge
