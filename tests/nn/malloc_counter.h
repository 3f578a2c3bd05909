// Test-only heap-allocation counter (glibc): the test binary that links malloc_counter.cc
// interposes malloc, calloc and the aligned entry points (posix_memalign, aligned_alloc,
// memalign: oneDNN's own buffers) and counts calls made while a MallocCounter is alive. Eigen's
// aligned allocations and operator new end in one of them. A process-wide counter is the only way
// to observe allocations made deep inside libraries; it is test-only state. Not thread-aware: count
// on a quiet process. Under ASan/TSan (whose allocator is malloc) it counts through the sanitizer's
// allocation hooks instead of interposing malloc.
#ifndef LODGE_TESTS_NN_MALLOC_COUNTER_H_
#define LODGE_TESTS_NN_MALLOC_COUNTER_H_

namespace lodge::nn_testing {

class MallocCounter {
 public:
  MallocCounter();   // starts counting from 0
  ~MallocCounter();  // stops counting
  long count() const;
  // Allocations of at least kLargeBytes: buffers (activations, packing, scratchpads), as opposed
  // to the few small argument maps oneDNN's primitive execute builds per call.
  static constexpr unsigned long kLargeBytes = 1024;
  long large_count() const;  // every entry point, aligned ones included
  // Of those, the ones through posix_memalign / aligned_alloc / memalign (0 under sanitizers,
  // whose hooks do not name the entry point).
  long aligned_large_count() const;
  // Whether aligned_large_count() can be non-zero: false in a sanitizer build.
  static bool SeesEntryPoints();
  // Large allocations beyond what the GEMM library takes inside its calls: oneDNN 2.6.3's gemm
  // driver allocates its packing buffers with posix_memalign in every call (common/nn/ops/gemm.h),
  // so up to one aligned large allocation per library call (`library_calls` made while counting)
  // is the library's; everything else is ours. 0 when nothing of ours allocates.
  long large_beyond_library(long library_calls) const {
    const long lib = aligned_large_count() < library_calls ? aligned_large_count() : library_calls;
    return large_count() - lib;
  }
};

}  // namespace lodge::nn_testing

#endif  // LODGE_TESTS_NN_MALLOC_COUNTER_H_
