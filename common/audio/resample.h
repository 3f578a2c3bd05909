// Band-limited resampling, bit-exact to resampy 0.3.1 (the FineDance/LODGE pin) as librosa 0.7.2
// calls it: `load(..., res_type='kaiser_best')` and the CQT's octave halving
// `resample(y, 2, 1, res_type='kaiser_fast', scale=True)`.
//
// Filter tables (resampy `sinc_window`): h[k] = r * sinc(r * k / P) * kaiser(2NP+1, beta)[NP + k],
// k = 0..N*P (one half, N zero crossings, P samples per crossing, rolloff r), built once per
// process from the parameters (constants from resampy 0.3.1's shipped tables, recovered in
// golden/features/fullsong/summary.json `resampy_filters`):
//   kaiser_best: N 50, P 2^13, r 0.9173473712608761, beta 12.984585247040014
//   kaiser_fast: N 24, P 2^9,  r 0.8682120388377784, beta 9.903224416455277
// Kernel rules that make it bit-exact (golden/features/fullsong/README.md): for ratio < 1 the
// table is multiplied by the ratio (float64) and linearly interpolated (float64 `eta`); the
// fractional-position factor `scale` = min(1, ratio) is rounded to float32; each output sample
// is accumulated in float32 after every tap, left wing (nearest tap first), then right wing.
// Outputs are independent, so they are computed several at a time (the tap order within one
// output is kept): for integer rates, 8 lanes of outputs one period (p of ratio p/q) of the
// rate ratio apart share their table entries and read a lane-interleaved copy of the input
// ("phase-locked lanes"; bit-identical to the plain kernel, tested). Where the float64 time
// register is provably exact (1 / ratio == q / p with p a power of two: 44100 -> 15360 and
// 44100 -> 22050 among others), it equals t q / p, so the interpolated float64 tap weights
// depend only on the phase t mod p: they are computed once per request from the half window
// (p x ~300 doubles, the same operations as the per-tap rule; no interpolation table is built)
// and each interior output is a plain dot product in the same tap order, 8 outputs per vector
// (one AVX-512 register, or two AVX2 halves) ("exact phases"; bit-identical, tested).
// Work is split over threads when asked. Hand-written: no Debian library implements resampy's
// kernel (libsoxr's filters differ by up to 6.5 in MFCC, spec features-metrics.md §2.1).
//
// Thread safety: GetSincFilter() builds its tables once (thread-safe static); all functions are
// reentrant.
#ifndef LODGE_COMMON_AUDIO_RESAMPLE_H_
#define LODGE_COMMON_AUDIO_RESAMPLE_H_

#include <cstdint>
#include <vector>

#include "common/base/status.h"

namespace lodge::audio {

enum class ResampleFilter {
  kKaiserBest,  // resampy 'kaiser_best' (librosa load default)
  kKaiserFast,  // resampy 'kaiser_fast' (librosa 0.7.2 CQT octave halving)
};

// "kaiser_best" / "kaiser_fast".
const char* ResampleFilterName(ResampleFilter filter);

// One half of a windowed-sinc table, as resampy stores it.
struct SincFilter {
  int num_zeros = 0;             // zero crossings per wing
  int samples_per_crossing = 0;  // table resolution (resampy `precision` -> 2^precision)
  double rolloff = 0;
  double beta = 0;                  // Kaiser window shape
  std::vector<double> half_window;  // num_zeros * samples_per_crossing + 1 entries
};

// The immutable table for `filter`, built on first use.
const SincFilter& GetSincFilter(ResampleFilter filter);

// The Kaiser window of length m (scipy.signal.windows.kaiser, symmetric), with the Cephes
// Chebyshev I0 that numpy/scipy use. Exposed for tests.
std::vector<double> KaiserWindow(int64_t m, double beta);

struct ResampleOptions {
  ResampleFilter filter = ResampleFilter::kKaiserBest;
  // Threads to split the output over (results do not depend on it). 1 = the calling thread.
  int num_threads = 1;
  // Use the fast kernels for integer rates (exact phases, else phase-locked lanes; resample.cc);
  // false = the plain kernel. All give identical results (tested); the switch exists for tests
  // and benchmarks.
  bool phase_locked_lanes = true;
};

// resampy.resample(x, sr_orig, sr_new, filter): returns floor(n * sr_new / sr_orig) samples.
// InvalidArgument if a rate is not positive/finite or the output would be empty.
StatusOr<std::vector<float>> ResampyResample(const float* x, int64_t n, double sr_orig,
                                             double sr_new, const ResampleOptions& options = {});

// librosa 0.7.2 core.resample(y, orig_sr, target_sr, res_type, fix=True, scale): equal rates
// return the input; otherwise ResampyResample, then zero-pad/trim to ceil(n * ratio) (librosa
// fix_length), then if `scale` divide by sqrt(ratio) in float32 (y_hat /= np.sqrt(ratio)).
StatusOr<std::vector<float>> LibrosaResample(const float* y, int64_t n, double orig_sr,
                                             double target_sr, bool scale = false,
                                             const ResampleOptions& options = {});

// LibrosaResample's output length: n for equal rates, else ceil(n * target_sr / orig_sr).
int64_t LibrosaResampledLength(int64_t n, double orig_sr, double target_sr);

// LibrosaResample into out (LibrosaResampledLength values), e.g. a buffer of the caller's that
// holds several signals. Same values and errors.
Status LibrosaResampleInto(const float* y, int64_t n, double orig_sr, double target_sr, bool scale,
                           const ResampleOptions& options, float* out);

}  // namespace lodge::audio

#endif  // LODGE_COMMON_AUDIO_RESAMPLE_H_
