#include "tests/nn/malloc_counter.h"

#include <atomic>
#include <cstddef>

extern "C" void* __libc_malloc(size_t size);

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_calls{0};
std::atomic<long> g_large{0};
}  // namespace

extern "C" void* malloc(size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) {
    g_calls.fetch_add(1, std::memory_order_relaxed);
    if (size >= lodge::nn_testing::MallocCounter::kLargeBytes) {
      g_large.fetch_add(1, std::memory_order_relaxed);
    }
  }
  return __libc_malloc(size);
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
