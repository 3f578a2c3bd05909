#include "common/features/onset.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "common/audio/stft.h"
#include "common/base/huge_pages.h"
#include "common/features/mel.h"
#include "common/features/spectral.h"

namespace lodge::features {

std::vector<float> OnsetStrengthFromDb(const Eigen::Ref<const MatrixRM>& db,
                                       const OnsetStrengthOptions& options) {
  const int64_t t_frames = db.rows();
  const int n_bands = static_cast<int>(db.cols());
  const int lag = options.lag;
  std::vector<float> env(static_cast<size_t>(t_frames), 0.0f);
  const int64_t pad = lag + (options.center ? options.n_fft / (2 * options.hop_length) : 0);
  std::vector<float> sum(static_cast<size_t>(n_bands));
  for (int64_t t = lag; t < t_frames; ++t) {
    // onset_env[:, t - lag] = max(0, S[:, t] - S[:, t - lag]); mean over bands in float32.
    const int64_t out = t - lag + pad;
    if (options.center && out >= t_frames) break;  // trimmed to T
    const float* cur = db.row(t).data();
    const float* prev = db.row(t - lag).data();
    float acc = 0.0f;
    for (int f = 0; f < n_bands; ++f) acc += std::max(0.0f, cur[f] - prev[f]);
    if (out < t_frames) env[out] = acc / static_cast<float>(n_bands);
  }
  return env;
}

StatusOr<std::vector<float>> OnsetStrength(std::span<const float> y, double sr,
                                           const OnsetStrengthOptions& options) {
  if (options.lag < 1) return InvalidArgumentError("onset_strength: lag must be >= 1");
  audio::StftOptions so;
  so.n_fft = options.n_fft;
  so.hop_length = options.hop_length;
  so.center = options.center;
  MelOptions mo;
  mo.n_mels = options.n_mels;
  mo.fmax = options.fmax;
  LODGE_ASSIGN_OR_RETURN(MatrixRM fb, MelFilterbank(sr, options.n_fft, mo));
  const MelProjector mel(std::move(fb));
  const auto n = static_cast<int64_t>(y.size());
  const int64_t frames = audio::NumStftFrames(n, so);
  HugeBuffer<float> db_buf(static_cast<size_t>(frames * options.n_mels));
  Eigen::Map<MatrixRM> db(db_buf.data(), frames, options.n_mels);
  LODGE_RETURN_IF_ERROR(audio::ForEachMagnitudeBlock(
      y.data(), n, so,
      [&](int, int64_t t0, int count, const float* lanes) {
        // |X| squared in float32 = PowerSpectrogram(power 2), then the mel product.
        mel.ApplyLanes(lanes, count, /*square=*/true, db.row(t0).data(), options.n_mels);
      },
      options.num_threads));
  PowerToDb(db);
  return OnsetStrengthFromDb(db, options);
}

PeakPickOptions OnsetDetectDefaults(double sr, int hop_length) {
  // Python float floor division k * sr // hop, then peak_pick's np.ceil -> int.
  auto fl = [&](double k) { return std::floor(k * sr / hop_length); };
  PeakPickOptions o;
  o.pre_max = static_cast<int>(std::ceil(fl(0.03)));
  o.post_max = static_cast<int>(std::ceil(fl(0.00) + 1));
  o.pre_avg = static_cast<int>(std::ceil(fl(0.10)));
  o.post_avg = static_cast<int>(std::ceil(fl(0.10) + 1));
  o.wait = static_cast<int>(std::ceil(fl(0.03)));
  o.delta = 0.07;
  return o;
}

StatusOr<std::vector<int64_t>> PeakPick(std::span<const float> x, const PeakPickOptions& o) {
  if (o.pre_max < 0 || o.pre_avg < 0 || o.wait < 0) {
    return InvalidArgumentError("peak_pick: pre_max, pre_avg and wait must be >= 0");
  }
  if (o.post_max < 1 || o.post_avg < 1) {
    return InvalidArgumentError("peak_pick: post_max and post_avg must be >= 1");
  }
  const int64_t n = static_cast<int64_t>(x.size());
  std::vector<int64_t> peaks;
  if (n == 0) return peaks;
  // Moving mean: scipy uniform_filter1d(x, size, mode='nearest', origin) — a float64 running
  // sum over the edge-extended line, each output stored as float32.
  const int size = o.pre_avg + o.post_avg;
  const int origin = static_cast<int>(std::ceil(0.5 * (o.pre_avg - o.post_avg)));
  // scipy NI_UniformFilter1D: output i averages input [i - size1, i + size2].
  const int size1 = size / 2 + origin;
  const int size2 = size - size / 2 - 1 - origin;
  auto at = [&](int64_t i) { return x[std::clamp<int64_t>(i, 0, n - 1)]; };
  std::vector<float> mov_avg(static_cast<size_t>(n));
  {
    double tmp = 0.0;
    for (int64_t i = -size1; i <= size2; ++i) tmp += at(i);
    tmp /= size;
    mov_avg[0] = static_cast<float>(tmp);
    for (int64_t i = 1; i < n; ++i) {
      tmp += (static_cast<double>(at(i + size2)) - static_cast<double>(at(i - 1 - size1))) / size;
      mov_avg[i] = static_cast<float>(tmp);
    }
  }
  // Truncated means at both ends: np.mean(x[max(0, n - pre_avg) : n + post_avg]) in float32.
  auto truncated_mean = [&](int64_t i) {
    const int64_t a = std::max<int64_t>(0, i - o.pre_avg), b = std::min<int64_t>(n, i + o.post_avg);
    float s = 0.0f;
    for (int64_t j = a; j < b; ++j) s += x[j];
    return static_cast<float>(static_cast<double>(s) / static_cast<double>(b - a));
  };
  for (int64_t i = 0; i - o.pre_avg < 0 && i < n; ++i) mov_avg[i] = truncated_mean(i);
  for (int64_t i = std::max<int64_t>(0, n - o.post_avg); i < n; ++i) mov_avg[i] = truncated_mean(i);

  const float delta = static_cast<float>(o.delta);
  int64_t last = std::numeric_limits<int64_t>::min() / 2;
  for (int64_t i = 0; i < n; ++i) {
    // Moving max over [i - pre_max, i + post_max), truncated at the ends.
    float mx = x[i];
    for (int64_t j = std::max<int64_t>(0, i - o.pre_max); j < std::min<int64_t>(n, i + o.post_max);
         ++j)
      mx = std::max(mx, x[j]);
    const float v = x[i];
    if (v != mx || v == 0.0f) continue;
    if (!(v >= mov_avg[i] + delta)) continue;
    if (i > last + o.wait) {
      peaks.push_back(i);
      last = i;
    }
  }
  return peaks;
}

StatusOr<std::vector<int64_t>> OnsetDetect(std::span<const float> env, double sr, int hop_length) {
  if (!(sr > 0) || hop_length <= 0) {
    return InvalidArgumentError("onset_detect: sr and hop_length must be positive");
  }
  std::vector<float> e(env.begin(), env.end());
  for (float v : e) {
    if (!std::isfinite(v)) return InvalidArgumentError("onset_detect: non-finite onset envelope");
  }
  if (e.empty()) return std::vector<int64_t>{};
  const float mn = *std::min_element(e.begin(), e.end());
  for (float& v : e) v -= mn;
  const float mx = *std::max_element(e.begin(), e.end());
  if (mx == 0.0f) return std::vector<int64_t>{};  // "not onset_envelope.any()"
  for (float& v : e) v /= mx;
  return PeakPick(e, OnsetDetectDefaults(sr, hop_length));
}

}  // namespace lodge::features
