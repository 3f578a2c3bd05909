// Mel filterbank (librosa 0.7.2 `filters.mel`, htk=False: Slaney mel scale; norm=1: Slaney area
// normalisation) and the mel spectrogram (spec features-metrics.md §2.3).
//
// Slaney mel: m(f) = f / (200/3) below 1000 Hz, 15 + ln(f/1000) / (ln(6.4)/27) above. Band edges
// f_i = m^-1(linspace(m(fmin), m(fmax), n_mels + 2)); FFT bin k at k * sr / n_fft (linspace(0,
// sr/2, 1 + n_fft/2)). Weight of band i at bin k: max(0, min(lower, upper)) stored in float32,
// then multiplied (float32 * float64 -> float32) by 2 / (f_{i+2} - f_i), as librosa does it.
// Bands whose edges lie above sr/2 (onset_strength's fmax = 11025 at sr 15360) are all zero.
//
// Layouts: filterbank (n_mels, 1 + n_fft/2) row-major float32; power spectrogram input and mel
// spectrogram output frame-major: (T, 1 + n_fft/2) -> (T, n_mels).
//
// Hand-written: no Debian C/C++ library reproduces librosa's Slaney filterbank to the bit.
// Thread safety: pure functions.
#ifndef LODGE_COMMON_FEATURES_MEL_H_
#define LODGE_COMMON_FEATURES_MEL_H_

#include <cstdint>
#include <vector>

#include "common/base/status.h"
#include "common/base/tensor.h"

namespace lodge::features {

struct MelOptions {
  int n_mels = 128;    // librosa default
  double fmin = 0.0;   // librosa default
  double fmax = -1.0;  // <= 0: sr / 2 (librosa fmax=None)
};

// Slaney Hz <-> mel (librosa hz_to_mel / mel_to_hz, htk=False), float64.
double HzToMel(double hz);
double MelToHz(double mel);

// librosa mel_frequencies(n, fmin, fmax): n edge frequencies, float64.
std::vector<double> MelFrequencies(int n, double fmin, double fmax);

// The (n_mels, 1 + n_fft/2) float32 filterbank. InvalidArgument for non-positive sr / n_fft /
// n_mels or fmin >= fmax.
StatusOr<MatrixRM> MelFilterbank(double sr, int n_fft, const MelOptions& options = {});

// A filterbank applied one frame at a time over each band's non-zero bin range (the same
// products, float64 accumulation order and float32 rounding as ApplyFilterbank). Immutable after
// construction; Apply is thread-safe.
class MelProjector {
 public:
  explicit MelProjector(MatrixRM filterbank);
  Eigen::Index n_mels() const { return filterbank_.rows(); }
  Eigen::Index n_bins() const { return filterbank_.cols(); }
  // out[b] = float32(sum_k v[k] * w[b, k]) with v[k] = row[k], or row[k] * row[k] in float32
  // when `square` (|STFT| in, the power spectrogram's values used).
  void Apply(const float* row, bool square, float* out) const;
  // The same for kLanes = 8 frames in lane layout (lanes[k * 8 + l] = bin k of frame l, as
  // audio::ForEachMagnitudeBlock delivers them), all lanes at once; frame l < count goes to
  // out[l * out_stride + b]. Each frame's values equal Apply's.
  void ApplyLanes(const float* lanes, int count, bool square, float* out, int64_t out_stride) const;

 private:
  MatrixRM filterbank_;
  std::vector<Eigen::Index> first_, last_;  // band b is non-zero over bins [first, last)
};

// power (T, 1 + n_fft/2) times the filterbank transposed: (T, n_mels), float32 (np.dot; here
// over each band's non-zero bins, summed in float64 then rounded).
MatrixRM ApplyFilterbank(const MatrixRM& power, const MatrixRM& filterbank);
// The same from |STFT| (power 1): each bin squared in float32 first, exactly the values
// PowerSpectrogram(power 2) would hold, without materialising that (T, 1 + n_fft/2) matrix.
MatrixRM ApplyFilterbankToMagnitude(const MatrixRM& magnitude, const MatrixRM& filterbank);

}  // namespace lodge::features

#endif  // LODGE_COMMON_FEATURES_MEL_H_
