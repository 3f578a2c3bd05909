// librosa 0.7.2 estimate_tuning / piptrack / pitch_tuning; see tuning.h.
#include "common/chroma/tuning.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "common/audio/stft.h"

namespace lodge::chroma {
namespace {

// hz_to_octs reference: A440 / 16 = 27.5 Hz (librosa time_frequency.hz_to_octs).
constexpr double kOctsRefHz = 440.0 / 16.0;

// np.median over float32 values: the mean of the middle two is float32 arithmetic.
float MedianF(std::vector<float> v) {
  const size_t n = v.size();
  std::nth_element(v.begin(), v.begin() + n / 2, v.end());
  const float hi = v[n / 2];
  if (n % 2 == 1) return hi;
  const float lo = *std::max_element(v.begin(), v.begin() + n / 2);
  return (lo + hi) / 2.0f;
}

}  // namespace

TuningEstimator::TuningEstimator(double sr, int n_fft, int bins_per_octave)
    : sr_(sr), n_fft_(n_fft), bins_per_octave_(bins_per_octave) {}

void TuningEstimator::AddFrame(const float* frame, int n_bins, int stride) {
  const float* s = frame;
  if (stride != 1) {
    row_.resize(static_cast<size_t>(n_bins));
    for (int k = 0; k < n_bins; ++k) row_[k] = frame[static_cast<int64_t>(k) * stride];
    s = row_.data();
  }
  const double sr = sr_;
  const int n_fft = n_fft_;
  const double fmax = std::min(kPiptrackFmax, sr / 2.0);
  const double bin_hz = (sr / 2.0) / (n_fft / 2);  // fft_frequencies = linspace(0, sr/2, bins)
  const float tiny = std::numeric_limits<float>::min();
  masked_.resize(static_cast<size_t>(n_bins));
  float* masked = masked_.data();
  {
    const float ref = kPiptrackThreshold * *std::max_element(s, s + n_bins);
    for (int k = 0; k < n_bins; ++k) masked[k] = s[k] > ref ? s[k] : 0.0f;
    // Interior bins only: avg/shift are zero-padded at k = 0 and k = n_bins-1, and those bins
    // are outside [150, 4000) Hz anyway at the rates used.
    for (int k = 1; k + 1 < n_bins; ++k) {
      const double f = k * bin_hz;
      if (!(kPiptrackFmin <= f && f < fmax)) continue;
      // util.localmax along frequency with edge padding.
      if (!(masked[k] > masked[k - 1] && masked[k] >= masked[k + 1])) continue;
      // float32 arithmetic as numpy on float32 S.
      const float avg = 0.5f * (s[k + 1] - s[k - 1]);
      float shift = 2.0f * s[k] - s[k + 1] - s[k - 1];
      shift = avg / (shift + (std::abs(shift) < tiny ? 1.0f : 0.0f));
      const float dskew = 0.5f * avg * shift;
      const double pitch = (static_cast<double>(k) + static_cast<double>(shift)) * sr / n_fft;
      pitches_.push_back(pitch);
      mags_.push_back(s[k] + dskew);
    }
  }
}

void TuningEstimator::Merge(const TuningEstimator& other) {
  pitches_.insert(pitches_.end(), other.pitches_.begin(), other.pitches_.end());
  mags_.insert(mags_.end(), other.mags_.begin(), other.mags_.end());
}

double TuningEstimator::Estimate() const {
  const std::vector<double>& pitches = pitches_;
  const std::vector<float>& mags = mags_;
  const int bins_per_octave = bins_per_octave_;
  // estimate_tuning: threshold = median(mag[pitch > 0]); keep mag >= threshold and pitch > 0.
  std::vector<float> positive_mags;
  for (size_t i = 0; i < pitches.size(); ++i) {
    if (pitches[i] > 0) positive_mags.push_back(mags[i]);
  }
  if (positive_mags.empty()) return 0.0;  // pitch_tuning of an empty set (librosa warns)
  const float threshold = MedianF(positive_mags);

  // pitch_tuning: residual = (bpo * log2(f / 27.5)) mod 1, minus 1 where >= 0.5; histogram over
  // linspace(-0.5, 0.5, 101) (last bin closed); the left edge of the first fullest bin.
  const int n_hist = static_cast<int>(std::ceil(1.0 / kTuningResolution));
  std::vector<double> edges(n_hist + 1);
  const double step = 1.0 / n_hist;
  for (int i = 0; i < n_hist; ++i) edges[i] = i * step + -0.5;
  edges[n_hist] = 0.5;
  std::vector<int64_t> counts(n_hist, 0);
  for (size_t i = 0; i < pitches.size(); ++i) {
    if (!(pitches[i] > 0) || !(mags[i] >= threshold)) continue;
    double r = std::fmod(bins_per_octave * std::log2(pitches[i] / kOctsRefHz), 1.0);
    if (r < 0) r += 1.0;  // np.mod has the sign of the divisor
    if (r >= 1.0) r = 0.0;
    if (r >= 0.5) r -= 1.0;
    // Bin j with edges[j] <= r < edges[j+1] (the last bin includes 0.5).
    auto j = static_cast<int>(std::upper_bound(edges.begin(), edges.end(), r) - edges.begin()) - 1;
    if (j < 0) continue;
    if (j >= n_hist) j = n_hist - 1;
    ++counts[j];
  }
  const auto best = std::max_element(counts.begin(), counts.end()) - counts.begin();
  return edges[best];
}

double EstimateTuningFromMagnitude(const MatrixRM& S, double sr, int n_fft, int bins_per_octave) {
  TuningEstimator est(sr, n_fft, bins_per_octave);
  for (Eigen::Index t = 0; t < S.rows(); ++t)
    est.AddFrame(S.row(t).data(), static_cast<int>(S.cols()));
  return est.Estimate();
}

StatusOr<double> EstimateTuning(std::span<const float> y, double sr, int bins_per_octave) {
  if (y.empty()) return InvalidArgumentError("estimate_tuning: empty signal");
  if (!(sr > 0) || !std::isfinite(sr)) {
    return InvalidArgumentError("estimate_tuning: sample rate must be positive");
  }
  for (size_t i = 0; i < y.size(); ++i) {
    if (!std::isfinite(y[i])) {
      return InvalidArgumentError("estimate_tuning: sample " + std::to_string(i) +
                                  " is not finite");
    }
  }
  audio::StftOptions options;
  options.n_fft = kTuningNfft;
  options.hop_length = kTuningHop;
  options.window = audio::WindowType::kHann;
  options.pad_mode = audio::PadMode::kReflect;
  // PowerSpectrogram(power 1)'s values, consumed block by block (no spectrogram is stored).
  TuningEstimator est(sr, kTuningNfft, bins_per_octave);
  const int nb = kTuningNfft / 2 + 1;
  const Status st =
      audio::ForEachMagnitudeBlock(y.data(), static_cast<int64_t>(y.size()), options,
                                   [&](int, int64_t, int count, const float* lanes) {
                                     for (int l = 0; l < count; ++l)
                                       est.AddFrame(lanes + l, nb, audio::kMagnitudeBlock);
                                   });
  if (!st.ok()) return st.WithContext("estimate_tuning");
  return est.Estimate();
}

}  // namespace lodge::chroma
