// Transparent-huge-page advice for large, freshly allocated buffers.
//
// On these machines a first touch of a fresh 4 KiB page costs ~12-15 us (a 64 MB buffer: ~200 ms
// of CPU), while THP is in "madvise" mode: advising 2 MiB pages before the first touch cuts that
// ~30x. AdviseHugePages() must run after allocation and before the buffer is written; it only
// advises the 2 MiB-aligned interior of the range, is a no-op for buffers under 4 MiB, and
// ignores failure (the advice is an optimisation, never needed for correctness).
// ReserveHuge(v, n) = v.reserve(n) + advice, for std::vector buffers that are then filled.
//
// Thread safety: reentrant (madvise on memory the caller owns).
#ifndef LODGE_COMMON_AUDIO_HUGE_PAGES_H_
#define LODGE_COMMON_AUDIO_HUGE_PAGES_H_

#include <cstddef>
#include <vector>

namespace lodge::audio {

void AdviseHugePages(void* data, size_t bytes);

template <typename T>
void ReserveHuge(std::vector<T>& v, size_t n) {
  if (v.capacity() >= n) return;
  v.reserve(n);
  AdviseHugePages(v.data(), v.capacity() * sizeof(T));
}

}  // namespace lodge::audio

#endif  // LODGE_COMMON_AUDIO_HUGE_PAGES_H_
