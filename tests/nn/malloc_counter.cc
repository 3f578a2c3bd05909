#include "tests/nn/malloc_counter.h"

#include <atomic>
#include <cstddef>

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define LODGE_SANITIZER_ALLOCATOR 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define LODGE_SANITIZER_ALLOCATOR 1
#endif
#endif
#ifndef LODGE_SANITIZER_ALLOCATOR
#define LODGE_SANITIZER_ALLOCATOR 0
#endif
#if LODGE_SANITIZER_ALLOCATOR
#include <sanitizer/allocator_interface.h>
#endif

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

#if LODGE_SANITIZER_ALLOCATOR
// Under ASan/TSan the sanitizer's allocator is malloc; interposing malloc here would hand it
// glibc's blocks. It reports every allocation (malloc, calloc, operator new, aligned) to hooks
// instead (<sanitizer/allocator_interface.h>), installed once by the first MallocCounter.
namespace {
void OnMalloc(const volatile void* /*ptr*/, size_t size) { Count(size); }
void OnFree(const volatile void* /*ptr*/) {}
}  // namespace
#else
extern "C" void* __libc_malloc(size_t size);
extern "C" void* __libc_calloc(size_t n, size_t size);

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
#endif  // LODGE_SANITIZER_ALLOCATOR

namespace lodge::nn_testing {

MallocCounter::MallocCounter() {
#if LODGE_SANITIZER_ALLOCATOR
  static const int installed = __sanitizer_install_malloc_and_free_hooks(OnMalloc, OnFree);
  (void)installed;
#endif
  g_calls = 0;
  g_large = 0;
  g_counting = true;
}
MallocCounter::~MallocCounter() { g_counting = false; }
long MallocCounter::count() const { return g_calls.load(); }
long MallocCounter::large_count() const { return g_large.load(); }

}  // namespace lodge::nn_testing
