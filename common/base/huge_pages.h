// Transparent-huge-page advice for large, freshly allocated buffers.
//
// The first touch of each fresh 4 KiB page is a page fault; with THP in "madvise" mode, advising
// 2 MiB pages before the first touch replaces 512 of them by one. AdviseHugePages() must run
// after allocation and before the buffer is written; it only advises the 2 MiB-aligned interior
// of the range, is a no-op for buffers under 4 MiB, and ignores failure (the advice is an
// optimisation, never needed for correctness).
// ReserveHuge(v, n) = v.reserve(n) + advice, for std::vector buffers that are then filled
// (malloc's large blocks are not 2 MiB-aligned, so up to 2 MiB at each end stays in 4 KiB pages).
// HugeBuffer<T>: an uninitialised array for internal scratch that is 2 MiB-aligned and advised
// as a whole from kHugeBufferMinBytes on (every page of it is a huge page: a 2.8 MB buffer costs
// 2 huge-page faults instead of ~700 small ones), plain heap memory below that (where malloc
// reuses freed memory and a whole 2 MiB page would cost more to clear than it saves).
//
// Thread safety: reentrant (madvise on memory the caller owns).
#ifndef LODGE_COMMON_BASE_HUGE_PAGES_H_
#define LODGE_COMMON_BASE_HUGE_PAGES_H_

#include <cstddef>
#include <cstdlib>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

namespace lodge {

void AdviseHugePages(void* data, size_t bytes);

inline constexpr size_t kHugeBufferMinBytes = size_t{1} << 20;
// Memory for HugeBuffer (see above); release with std::free. nullptr only if out of memory.
void* AllocateHugeBuffer(size_t bytes);

template <typename T>
class HugeBuffer {
  static_assert(std::is_trivially_copyable_v<T> && std::is_trivially_destructible_v<T>);

 public:
  HugeBuffer() = default;
  explicit HugeBuffer(size_t n)
      : data_(static_cast<T*>(AllocateHugeBuffer(n * sizeof(T)))), size_(n) {
    if (data_ == nullptr && n > 0) throw std::bad_alloc();
  }
  ~HugeBuffer() { std::free(data_); }
  HugeBuffer(HugeBuffer&& o) noexcept : data_(o.data_), size_(o.size_) {
    o.data_ = nullptr;
    o.size_ = 0;
  }
  HugeBuffer& operator=(HugeBuffer&& o) noexcept {
    std::swap(data_, o.data_);
    std::swap(size_, o.size_);
    return *this;
  }
  HugeBuffer(const HugeBuffer&) = delete;
  HugeBuffer& operator=(const HugeBuffer&) = delete;

  T* data() { return data_; }
  const T* data() const { return data_; }
  size_t size() const { return size_; }
  T& operator[](size_t i) { return data_[i]; }
  const T& operator[](size_t i) const { return data_[i]; }

 private:
  T* data_ = nullptr;
  size_t size_ = 0;
};

template <typename T>
void ReserveHuge(std::vector<T>& v, size_t n) {
  if (v.capacity() >= n) return;
  v.reserve(n);
  AdviseHugePages(v.data(), v.capacity() * sizeof(T));
}

}  // namespace lodge

#endif  // LODGE_COMMON_BASE_HUGE_PAGES_H_
