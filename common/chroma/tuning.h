// Tuning estimate equal to librosa 0.7.2 `estimate_tuning(y=y, sr=sr, bins_per_octave=12)` as
// called by `cqt(tuning=None)` inside `chroma_cens` (spec features-metrics.md §2.9 (a)).
//
// piptrack on |STFT| (n_fft 2048, hop 512, periodic Hann, centred, reflect padding; float32
// magnitudes): per frame, bins with 150 <= f < 4000 Hz that are local maxima of |X|*[|X| > 0.1 max]
// give a parabolic pitch and magnitude; pitches whose magnitude reaches the median are folded to
// a residual in [-0.5, 0.5) bins; the tuning is the left edge of the fullest of 100 histogram bins.
// Unit: fractions of one CQT bin (-0.50, -0.49, ..., 0.49). No candidate -> 0.
//
// Magnitude layout: frame-major (T, n_fft/2 + 1) row-major float32, i.e.
// lodge::audio::PowerSpectrogram(y, n, {}, /*power=*/1) (the transpose of numpy's |stft|). The
// features assembly can compute that once and reuse its float32 square as the mel power
// spectrogram (PowerSpectrogram's power 2 is exactly that square).
// Thread-safety: pure functions.
#ifndef LODGE_COMMON_CHROMA_TUNING_H_
#define LODGE_COMMON_CHROMA_TUNING_H_

#include <span>
#include <vector>

#include "common/base/status.h"
#include "common/base/tensor.h"

namespace lodge::chroma {

// librosa 0.7.2 defaults (pitch.py: estimate_tuning / piptrack).
inline constexpr int kTuningNfft = 2048;
inline constexpr int kTuningHop = 512;           // piptrack hop = n_fft / 4
inline constexpr double kPiptrackFmin = 150.0;   // Hz
inline constexpr double kPiptrackFmax = 4000.0;  // Hz
inline constexpr float kPiptrackThreshold = 0.1f;
inline constexpr double kTuningResolution = 0.01;  // histogram bin width, in bins

// The same fed one |STFT| frame at a time (frames in order; or several estimators over
// disjoint frame ranges, merged in frame order: the result is a function of the multiset of
// candidates, so it does not depend on the split). Not thread-safe; one per thread.
class TuningEstimator {
 public:
  TuningEstimator(double sr, int n_fft, int bins_per_octave);
  // s: bins 0..n_bins-1 of one frame's float32 magnitude, bin k at s[k * stride] (stride 8:
  // one lane of audio::ForEachMagnitudeBlock's layout).
  void AddFrame(const float* s, int n_bins, int stride = 1);
  // Appends other's candidates after this one's.
  void Merge(const TuningEstimator& other);
  // The tuning of all frames added (0 without candidates).
  double Estimate() const;

 private:
  double sr_;
  int n_fft_;
  int bins_per_octave_;
  std::vector<double> pitches_;
  std::vector<float> mags_;
  std::vector<float> masked_;
  std::vector<float> row_;  // a strided frame gathered
};

// From a precomputed magnitude spectrogram (one row per frame, columns = bins 0..n_fft/2).
double EstimateTuningFromMagnitude(const MatrixRM& mag, double sr, int n_fft, int bins_per_octave);

// From the signal (computes the STFT). Errors: empty or non-finite y, sr <= 0.
StatusOr<double> EstimateTuning(std::span<const float> y, double sr, int bins_per_octave = 12);

}  // namespace lodge::chroma

#endif  // LODGE_COMMON_CHROMA_TUNING_H_
