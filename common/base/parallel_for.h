// Fork-join loops over independent work items, with no pool kept between calls (each call
// starts its threads and joins them before returning; the caller is worker 0).
//
// ParallelFor: fn(task, worker) for task in [0, num_tasks), tasks handed out in index order from
// an atomic counter, so uneven tasks balance. After the first failure no new task starts; the
// error of the lowest failed task index is returned (an exception thrown by fn becomes an
// Internal error, so none crosses the thread boundary). `worker` in [0, threads) lets each
// thread use its own pre-allocated scratch. Results must not depend on which worker ran a task.
//
// ParallelRanges: [0, n) cut into `parts` contiguous ranges, part p = [n*p/parts,
// n*(p+1)/parts), each run by fn(part, begin, end) on its own thread (part 0 on the caller).
// For kernels that stream through a range with state carried from one item to the next; their
// results must not depend on where the ranges are cut. fn must not throw.
//
// threads <= 0 means every core (ResolveThreads). Thread safety: fn is called concurrently from
// different threads with distinct tasks / ranges.
#ifndef LODGE_COMMON_BASE_PARALLEL_FOR_H_
#define LODGE_COMMON_BASE_PARALLEL_FOR_H_

#include <cstdint>
#include <functional>

#include "common/base/status.h"

namespace lodge {

// threads <= 0 means std::thread::hardware_concurrency() (at least 1).
int ResolveThreads(int threads);

Status ParallelFor(int num_tasks, int threads,
                   const std::function<Status(int task, int worker)>& fn);

void ParallelRanges(int64_t n, int parts,
                    const std::function<void(int part, int64_t begin, int64_t end)>& fn);

}  // namespace lodge

#endif  // LODGE_COMMON_BASE_PARALLEL_FOR_H_
