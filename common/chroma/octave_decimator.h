// Fast exact octave halving for the CQT recursion: librosa 0.7.2 `resample(y, 2, 1,
// res_type='kaiser_fast', scale=True)` (resampy 0.3.1 kaiser_fast, fix_length to ceil(n/2),
// then y / float32(sqrt(0.5))), bit-identical to lodge::audio::LibrosaResample with
// ResampleFilter::kKaiserFast, scale=true (tested).
//
// Why it exists: at ratio 1/2 every output sits on an input sample (resampy's time register is
// 2t exactly), so the interpolation fraction is 0 and the taps are the fixed table entries
// h[256 i] * 0.5 (left wing, x[2t - i], 48 taps) and h[256 (i + 1)] * 0.5 (right wing,
// x[2t + 1 + i], 47 taps). The general kernel recomputes positions and interpolated weights per
// tap; this one deinterleaves x into even/odd samples and runs 8 outputs in lockstep over
// contiguous data, keeping resampy's per-output tap order and its float32 rounding after every
// tap (sum formed in double, then rounded to float, as the general kernel does). Edges (fewer
// taps) use the same per-tap rule one output at a time. The table comes from
// lodge::audio::GetSincFilter(kKaiserFast); nothing of the resampler is re-derived here.
// (A candidate to move into common/audio as ResampyResample's 2:1 fast path.)
//
// Thread-safety: reentrant; the weights are an immutable table behind a function.
#ifndef LODGE_COMMON_CHROMA_OCTAVE_DECIMATOR_H_
#define LODGE_COMMON_CHROMA_OCTAVE_DECIMATOR_H_

#include <span>
#include <vector>

#include "common/base/status.h"

namespace lodge::chroma {

// ceil(n/2) samples. InvalidArgument for n < 2 (resampy's output would be empty). Where the CPU
// runs AVX-512 (ActiveSimdLevel(), common/base/simd.h), this is lodge::audio::LibrosaResample's
// exact-phase kernel (faster on 2:1 than the blocks here); otherwise the AVX/scalar blocks
// below. All bit-identical (tested).
// num_threads: split over threads where the exact-phase kernel is used (same result).
StatusOr<std::vector<float>> HalveKaiserFast(std::span<const float> y, int num_threads = 1);

namespace internal {
// The same with the AVX block kernel (use_simd, honoured only where the CPU runs AVX2) or the
// portable scalar block kernel; HalveKaiserFast uses the AVX one when available. Exposed so
// tests cover both.
StatusOr<std::vector<float>> HalveKaiserFastWith(std::span<const float> y, bool use_simd);
}  // namespace internal

}  // namespace lodge::chroma

#endif  // LODGE_COMMON_CHROMA_OCTAVE_DECIMATOR_H_
