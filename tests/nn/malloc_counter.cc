#include "tests/nn/malloc_counter.h"

#include <atomic>
#include <cerrno>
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
std::atomic<long> g_aligned_large{0};

void Count(size_t bytes, bool aligned = false) {
  if (g_counting.load(std::memory_order_relaxed)) {
    g_calls.fetch_add(1, std::memory_order_relaxed);
    if (bytes >= lodge::nn_testing::MallocCounter::kLargeBytes) {
      g_large.fetch_add(1, std::memory_order_relaxed);
      if (aligned) g_aligned_large.fetch_add(1, std::memory_order_relaxed);
    }
  }
}
}  // namespace

#if LODGE_SANITIZER_ALLOCATOR
// Under ASan/TSan the sanitizer's allocator is malloc; interposing malloc here would hand it
// glibc's blocks. It reports every allocation (malloc, calloc, operator new, aligned) to hooks
// instead (<sanitizer/allocator_interface.h>), installed once by the first MallocCounter. The
// hooks do not say which entry point allocated, so aligned_large_count() stays 0 there.
namespace {
void OnMalloc(const volatile void* /*ptr*/, size_t size) { Count(size); }
void OnFree(const volatile void* /*ptr*/) {}
}  // namespace
#else
extern "C" void* __libc_malloc(size_t size);
extern "C" void* __libc_calloc(size_t n, size_t size);
extern "C" void* __libc_memalign(size_t alignment, size_t size);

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

// The aligned entry points (oneDNN allocates with posix_memalign, std::aligned_alloc and Eigen's
// hand-aligned builds may too): glibc's memalign under them, counted as aligned.
extern "C" int posix_memalign(void** out, size_t alignment, size_t size) {
  if (alignment % sizeof(void*) != 0 || (alignment & (alignment - 1)) != 0) return EINVAL;
  Count(size, /*aligned=*/true);
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}

extern "C" void* aligned_alloc(size_t alignment, size_t size) {
  Count(size, /*aligned=*/true);
  return __libc_memalign(alignment, size);
}

extern "C" void* memalign(size_t alignment, size_t size) {
  Count(size, /*aligned=*/true);
  return __libc_memalign(alignment, size);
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
  g_aligned_large = 0;
  g_counting = true;
}
MallocCounter::~MallocCounter() { g_counting = false; }
long MallocCounter::count() const { return g_calls.load(); }
long MallocCounter::large_count() const { return g_large.load(); }
long MallocCounter::aligned_large_count() const { return g_aligned_large.load(); }
bool MallocCounter::SeesEntryPoints() { return !LODGE_SANITIZER_ALLOCATOR; }

}  // namespace lodge::nn_testing
