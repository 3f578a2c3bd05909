// How the pipeline shares its threads between windows (SplitThreads). The loop itself is
// lodge::ParallelFor (common/base/parallel_for.h), re-exported here for the pipeline's callers.
//
// Thread safety: pure functions.
#ifndef LODGE_COMMON_PIPELINE_THREAD_POOL_H_
#define LODGE_COMMON_PIPELINE_THREAD_POOL_H_

#include "common/base/parallel_for.h"

namespace lodge::pipeline {

using lodge::ParallelFor;
using lodge::ResolveThreads;

// How `threads` cores are shared by `windows` independent windows: windows run side by side
// (the cheaper parallelism) and the cores left over go to each window's intra-op threads:
// windows = min(threads, windows), per_window = threads / windows (>= 1).
struct ThreadSplit {
  int windows = 1;
  int per_window = 1;
};
ThreadSplit SplitThreads(int threads, int windows);

}  // namespace lodge::pipeline

#endif  // LODGE_COMMON_PIPELINE_THREAD_POOL_H_
