#include "common/features/mel.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "common/audio/stft.h"
#include "common/base/check.h"

namespace lodge::features {
namespace {

// librosa 0.7.2 core/time_frequency.py hz_to_mel / mel_to_hz (Slaney, htk=False).
constexpr double kFMin = 0.0;
constexpr double kFSp = 200.0 / 3;
constexpr double kMinLogHz = 1000.0;
constexpr double kMinLogMel = (kMinLogHz - kFMin) / kFSp;  // 15
double LogStep() { return std::log(6.4) / 27.0; }

}  // namespace

double HzToMel(double hz) {
  double mel = (hz - kFMin) / kFSp;
  if (hz >= kMinLogHz) mel = kMinLogMel + std::log(hz / kMinLogHz) / LogStep();
  return mel;
}

double MelToHz(double mel) {
  double hz = kFMin + kFSp * mel;
  if (mel >= kMinLogMel) hz = kMinLogHz * std::exp(LogStep() * (mel - kMinLogMel));
  return hz;
}

std::vector<double> MelFrequencies(int n, double fmin, double fmax) {
  std::vector<double> mels = audio::Linspace(HzToMel(fmin), HzToMel(fmax), n);
  for (double& m : mels) m = MelToHz(m);
  return mels;
}

StatusOr<MatrixRM> MelFilterbank(double sr, int n_fft, const MelOptions& options) {
  if (!(sr > 0) || n_fft <= 0 || options.n_mels <= 0) {
    return InvalidArgumentError("mel filterbank: sr, n_fft and n_mels must be positive");
  }
  const double fmax = options.fmax > 0 ? options.fmax : sr / 2;
  if (!(options.fmin >= 0) || !(options.fmin < fmax)) {
    return InvalidArgumentError(
        "mel filterbank: need 0 <= fmin < fmax (fmin=" + std::to_string(options.fmin) +
        ", fmax=" + std::to_string(fmax) + ")");
  }
  const int n_mels = options.n_mels;
  const int n_bins = 1 + n_fft / 2;
  const std::vector<double> fftfreqs = audio::Linspace(0, sr / 2, n_bins);
  const std::vector<double> mel_f = MelFrequencies(n_mels + 2, options.fmin, fmax);
  MatrixRM weights(n_mels, n_bins);
  for (int i = 0; i < n_mels; ++i) {
    const double fdiff_lo = mel_f[i + 1] - mel_f[i];
    const double fdiff_hi = mel_f[i + 2] - mel_f[i + 1];
    const double enorm = 2.0 / (mel_f[i + 2] - mel_f[i]);
    for (int k = 0; k < n_bins; ++k) {
      // ramps = mel_f[:, None] - fftfreqs[None, :]
      const double lower = -(mel_f[i] - fftfreqs[k]) / fdiff_lo;
      const double upper = (mel_f[i + 2] - fftfreqs[k]) / fdiff_hi;
      const float w = static_cast<float>(std::max(0.0, std::min(lower, upper)));
      weights(i, k) = static_cast<float>(static_cast<double>(w) * enorm);
    }
  }
  return weights;
}

MelProjector::MelProjector(MatrixRM filterbank) : filterbank_(std::move(filterbank)) {
  // Each triangular band is non-zero over a short run of bins: multiply over that run only
  // (about 2 * n_bins products per frame instead of n_mels * n_bins), accumulating in float64.
  const Eigen::Index n_mels = filterbank_.rows(), n_bins = filterbank_.cols();
  first_.resize(n_mels);
  last_.resize(n_mels);
  for (Eigen::Index b = 0; b < n_mels; ++b) {
    Eigen::Index lo = 0, hi = n_bins;
    while (lo < n_bins && filterbank_(b, lo) == 0.0f) ++lo;
    while (hi > lo && filterbank_(b, hi - 1) == 0.0f) --hi;
    first_[b] = lo;
    last_[b] = hi;
  }
}

void MelProjector::Apply(const float* p, bool square, float* out) const {
  for (Eigen::Index b = 0; b < filterbank_.rows(); ++b) {
    const float* w = filterbank_.row(b).data();
    double acc = 0.0;
    if (square) {
      for (Eigen::Index k = first_[b]; k < last_[b]; ++k) {
        const float v = p[k] * p[k];  // float32 square, as PowerSpectrogram
        acc += static_cast<double>(v) * w[k];
      }
    } else {
      for (Eigen::Index k = first_[b]; k < last_[b]; ++k) acc += static_cast<double>(p[k]) * w[k];
    }
    out[b] = static_cast<float>(acc);
  }
}

void MelProjector::ApplyLanes(const float* lanes, int count, bool square, float* out,
                              int64_t out_stride) const {
  static_assert(audio::kMagnitudeBlock == 8, "lane layout of audio::ForEachMagnitudeBlock");
  typedef double V8d __attribute__((vector_size(64)));
  typedef float V8f __attribute__((vector_size(32)));
  for (Eigen::Index b = 0; b < filterbank_.rows(); ++b) {
    const float* w = filterbank_.row(b).data();
    V8d acc = {};
    for (Eigen::Index k = first_[b]; k < last_[b]; ++k) {
      V8f v;
      __builtin_memcpy(&v, lanes + k * 8, sizeof v);
      if (square) v = v * v;  // float32 square, as Apply
      acc += __builtin_convertvector(v, V8d) * static_cast<double>(w[k]);
    }
    for (int l = 0; l < count; ++l) out[l * out_stride + b] = static_cast<float>(acc[l]);
  }
}

namespace {

MatrixRM ApplyRows(const MatrixRM& power, const MatrixRM& filterbank, bool square) {
  LODGE_CHECK(power.cols() == filterbank.cols(), "power has %lld bins, filterbank %lld",
              static_cast<long long>(power.cols()), static_cast<long long>(filterbank.cols()));
  const MelProjector mel(filterbank);
  MatrixRM out(power.rows(), filterbank.rows());
  for (Eigen::Index t = 0; t < power.rows(); ++t)
    mel.Apply(power.row(t).data(), square, out.row(t).data());
  return out;
}

}  // namespace

MatrixRM ApplyFilterbank(const MatrixRM& power, const MatrixRM& filterbank) {
  return ApplyRows(power, filterbank, false);
}

MatrixRM ApplyFilterbankToMagnitude(const MatrixRM& magnitude, const MatrixRM& filterbank) {
  return ApplyRows(magnitude, filterbank, true);
}

}  // namespace lodge::features
