// Test-only heap-allocation counter (glibc): the test binary that links malloc_counter.cc
// interposes malloc and counts calls made while a MallocCounter is alive. Eigen's aligned
// allocations and operator new both end in malloc. A process-wide counter is the only way to
// observe allocations made deep inside libraries; it is test-only state. Not thread-aware:
// count on a quiet process. Under ASan/TSan (whose allocator is malloc) it counts through the
// sanitizer's allocation hooks instead of interposing malloc.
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
  long large_count() const;
};

}  // namespace lodge::nn_testing

#endif  // LODGE_TESTS_NN_MALLOC_COUNTER_H_
