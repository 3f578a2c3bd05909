#include "common/pipeline/thread_pool.h"

#include <algorithm>

namespace lodge::pipeline {

ThreadSplit SplitThreads(int threads, int windows) {
  ThreadSplit s;
  s.windows = std::max(1, std::min(threads, windows));
  s.per_window = std::max(1, threads / s.windows);
  return s;
}

}  // namespace lodge::pipeline
