// Chroma Energy Normalized Statistics equal to librosa 0.7.2 `chroma_cens(y, sr, hop_length,
// n_chroma=12)` with its defaults (tuning estimated, fmin C1, 7 octaves, bins_per_octave =
// n_chroma = 12, norm 2, win_len_smooth 41, hann) (spec features-metrics.md §2.9).
//
// Steps: tuning = EstimateTuning(y) (tuning.h); |CQT| with 12 bins/octave x 7 octaves from the
// tuned fmin (cqt.h); fold to 12 chroma classes (0.7.2's cq_to_chroma with base_c and the untuned
// C1 is an identity fold: class c sums bins c, c+12, ...); L1-normalise each frame; quantise
// 0.25 * ([c > 0.4] + [c > 0.2] + [c > 0.1] + [c > 0.05]); smooth along time with a 43-tap
// symmetric Hann (win_len_smooth + 2, end taps 0) divided by its sum, 'same' convolution with
// zeros outside; L2-normalise each frame. Frames whose norm is below the smallest normal double
// are left as they are (librosa util.normalize).
//
// Layouts: every chroma matrix here is (T, 12) row-major double, frame-major (the transpose of
// librosa's (12, T)); the CQT magnitude is (n_bins, T) as in cqt.h.
// Cost: the CQT filterbank depends on the estimated tuning, so it is built per call (about
// 0.2 ms: 12 filters of <= 128 taps); the work is the six kaiser_fast halvings and the per-octave
// 128-point STFTs with the sparse basis product (CqtMagnitudeInto: fused, huge-page scratch).
// Thread-safety: reentrant functions, no shared state.
#ifndef LODGE_COMMON_CHROMA_CHROMA_CENS_H_
#define LODGE_COMMON_CHROMA_CHROMA_CENS_H_

#include <span>

#include "common/base/status.h"
#include "common/base/tensor.h"
#include "common/chroma/cqt.h"

namespace lodge::chroma {

// chroma_cens defaults (librosa 0.7.2 feature/spectral.py).
inline constexpr int kNumChroma = 12;
inline constexpr int kChromaOctaves = 7;
inline constexpr int kCensSmoothLength = 41;  // win_len_smooth; the window has 41 + 2 taps
inline constexpr double kCensQuantSteps[4] = {0.4, 0.2, 0.1, 0.05};
inline constexpr double kCensQuantWeight = 0.25;

// Fold |CQT| (n_bins, T) to raw chroma (T, 12): class c = sum of bins c + 12 o (bpo 12).
// LODGE_CHECKs n_bins % 12 == 0.
MatrixRMd FoldChroma(const Eigen::Ref<const MatrixRMd>& cqt_mag);

// CENS from raw chroma (T, 12): L1 -> quantise -> 43-tap Hann smoothing -> L2.
MatrixRMd CensFromChroma(const MatrixRMd& chroma);

// Intermediate results, for tests and diagnostics.
struct ChromaCensResult {
  double tuning = 0;  // fractions of a bin
  MatrixRMd cqt_mag;  // (84, T)
  MatrixRMd chroma;   // raw folded chroma (T, 12)
  MatrixRMd cens;     // (T, 12)
};

// The whole chain with intermediates. `stft_magnitude`, if given, is |STFT| of y with the
// tuning parameters (n_fft 2048, hop 512, periodic Hann, centred, reflect) in the layout of
// lodge::audio::PowerSpectrogram(..., power 1): (1 + len(y)/512, 1025); the features assembly
// computes it for the mel spectrogram anyway, and passing it skips a second 2048-point STFT.
// Errors: empty/non-finite y, bad sr/hop, a magnitude of the wrong shape, resampler errors;
// messages start with "chroma_cens".
StatusOr<ChromaCensResult> ChromaCensDetailed(std::span<const float> y, double sr, int hop,
                                              const MatrixRM* stft_magnitude = nullptr);

// The chain from a given tuning (fractions of a bin), e.g. a TuningEstimator (tuning.h) fed
// the |STFT| frames the features assembly computes anyway. Same errors as ChromaCensDetailed.
// num_threads: the CQT's halvings and octave responses are split over threads (same result).
StatusOr<MatrixRMd> ChromaCensWithTuning(std::span<const float> y, double sr, int hop,
                                         double tuning, int num_threads = 1);

// (T, 12) CENS, T = 1 + len(y) / hop.
StatusOr<MatrixRMd> ChromaCens(std::span<const float> y, double sr = 15360, int hop = 512,
                               const MatrixRM* stft_magnitude = nullptr);

}  // namespace lodge::chroma

#endif  // LODGE_COMMON_CHROMA_CHROMA_CENS_H_
