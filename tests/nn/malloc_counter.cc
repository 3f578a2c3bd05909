#include "tests/nn/malloc_counter.h"

#include <atomic>
#include <cstddef>

extern "C" void* __libc_malloc(size_t size);
extern "C" void* __libc_calloc(size_t n, size_t size);

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_calls{0};
std::atomic<long> g_large{0};

void Count(size_t bytes) {
  if (g_counting.load(std::memory_order_relaxed)) {
    g_calls.fetch_add(1, std::memory_order_relaxed);
    if (bytes >= lodge::nn_testing::MallocCounter::kLargeBytes) {
      g_large.fetch_add(1, std::memory_order_relaxed);
    }
  }
}
}  // namespace

extern "C" void* malloc(size_t size) {
  Count(size);
  return __libc_malloc(size);
}

// GCC turns malloc + memset(0) into calloc (Eigen's setZero() of a fresh matrix in builds whose
// alignment needs no hand-aligned malloc, e.g. -march=x86-64-v2), so calloc counts too.
extern "C" void* calloc(size_t n, size_t size) {
  Count(n * size);
  return __libc_calloc(n, size);
}

namespace lodge::nn_testing {

MallocCounter::MallocCounter() {
  g_calls = 0;
  g_large = 0;
  g_counting = true;
}
MallocCounter::~MallocCounter() { g_counting = false; }
long MallocCounter::count() const { return g_calls.load(); }
long MallocCounter::large_count() const { return g_large.load(); }

}  // namespace lodge::nn_testing
