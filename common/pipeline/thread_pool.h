// ParallelFor: runs fn(task, worker) for task in [0, num_tasks) on `threads` threads (the caller
// is worker 0). Tasks are taken in index order from an atomic counter; the first non-OK Status
// stops the handing out of new tasks and is returned. `worker` in [0, threads) lets each thread
// use its own pre-allocated scratch. Results must not depend on which worker ran a task (the
// pipeline's noise is keyed by window, so they do not).
//
// Thread safety: fn is called concurrently from different threads with distinct tasks.
#ifndef LODGE_COMMON_PIPELINE_THREAD_POOL_H_
#define LODGE_COMMON_PIPELINE_THREAD_POOL_H_

#include <functional>

#include "common/base/status.h"

namespace lodge::pipeline {

// threads <= 0 means std::thread::hardware_concurrency().
int ResolveThreads(int threads);

// How `threads` cores are shared by `windows` independent windows: windows run side by side
// (the cheaper parallelism) and the cores left over go to each window's intra-op threads:
// windows = min(threads, windows), per_window = threads / windows (>= 1).
struct ThreadSplit {
  int windows = 1;
  int per_window = 1;
};
ThreadSplit SplitThreads(int threads, int windows);

Status ParallelFor(int num_tasks, int threads, const std::function<Status(int task, int worker)>& fn);

}  // namespace lodge::pipeline

#endif  // LODGE_COMMON_PIPELINE_THREAD_POOL_H_
