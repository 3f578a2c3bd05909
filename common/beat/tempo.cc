// librosa 0.7.2 beat.tempo; see tempo.h.
#include "common/beat/tempo.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "common/base/simd.h"

namespace lodge::beat {
namespace {

constexpr double kPi = 3.14159265358979323846;

// scipy.signal.get_window('hann', n, fftbins=True): periodic Hann.
std::vector<double> PeriodicHann(int n) {
  std::vector<double> w(n);
  for (int i = 0; i < n; ++i) w[i] = 0.5 - 0.5 * std::cos(2.0 * kPi * i / n);
  return w;
}

Status CheckEnvelope(std::span<const float> onset_env, double sr, int hop, const char* what) {
  if (!(sr > 0) || !std::isfinite(sr)) {
    return InvalidArgumentError(std::string(what) + ": sample rate must be positive, got " +
                                std::to_string(sr));
  }
  if (hop <= 0) {
    return InvalidArgumentError(std::string(what) + ": hop length must be positive, got " +
                                std::to_string(hop));
  }
  if (onset_env.empty()) return InvalidArgumentError(std::string(what) + ": empty onset envelope");
  for (size_t i = 0; i < onset_env.size(); ++i) {
    if (!std::isfinite(onset_env[i])) {
      return InvalidArgumentError(std::string(what) + ": onset envelope value " +
                                  std::to_string(i) + " is not finite");
    }
  }
  return OkStatus();
}

// Frames of the tempogram, one per SIMD lane. GCC aligns a 64-byte vector to 64 bytes only where
// AVX-512 is enabled, so vectors that baseline code allocates may sit on 16-byte boundaries: the
// kernels read and write them through V8dU, aligned to 16 at every level.
typedef double V8d __attribute__((vector_size(64)));
typedef double V8dU __attribute__((vector_size(64), aligned(16)));
constexpr int kLanes = 8;

// The lane kernel, one copy per SIMD level, and the copy this CPU runs.
namespace baseline {
#include "common/beat/tempo_lanes.inc"
}  // namespace baseline
LODGE_SIMD_BEGIN_AVX2
namespace avx2 {
#include "common/beat/tempo_lanes.inc"
}  // namespace avx2
LODGE_SIMD_END
LODGE_SIMD_BEGIN_AVX512
namespace avx512 {
#include "common/beat/tempo_lanes.inc"
}  // namespace avx512
LODGE_SIMD_END

decltype(&baseline::LaneAutocorrelation) Autocorrelation() {
  return PickForLevel(ActiveSimdLevel(), &avx512::LaneAutocorrelation, &avx2::LaneAutocorrelation,
                      &baseline::LaneAutocorrelation);
}

}  // namespace

int TempogramWindow(double sr, int hop) {
  // time_to_frames(ac_size): samples = int(ac_size * sr) (truncation), frames = samples // hop.
  const auto samples = static_cast<long long>(kTempoAcSizeSec * sr);
  return static_cast<int>(samples / hop);
}

StatusOr<std::vector<double>> MeanTempogram(std::span<const float> onset_env, double sr, int hop) {
  if (Status s = CheckEnvelope(onset_env, sr, hop, "tempogram"); !s.ok()) return s;
  const int win = TempogramWindow(sr, hop);
  if (win < 2) {
    return InvalidArgumentError("tempogram: autocorrelation window of " + std::to_string(win) +
                                " frames (sr " + std::to_string(sr) + ", hop " +
                                std::to_string(hop) + ") is too short");
  }
  const int n = static_cast<int>(onset_env.size());
  const int half = win / 2;

  // np.pad(env, half, mode='linear_ramp', end_values=0): the left ramp is
  // linspace(0, env[0], half, endpoint=False), the right one the mirror image towards env[-1];
  // values are rounded to the envelope's float32.
  std::vector<double> padded(n + 2 * half);
  const double left_step = static_cast<double>(onset_env.front()) / half;
  const double right_step = static_cast<double>(onset_env.back()) / half;
  for (int i = 0; i < half; ++i) {
    padded[i] = static_cast<float>(i * left_step);
    padded[n + 2 * half - 1 - i] = static_cast<float>(i * right_step);
  }
  for (int i = 0; i < n; ++i) padded[half + i] = onset_env[i];

  const std::vector<double> window = PeriodicHann(win);
  // Frame t covers padded[t, t + win) (util.frame with hop 1, truncated to the first n frames),
  // times the window. kLanes frames at a time, one per SIMD lane: lane l of f[i] is sample i of
  // frame t0 + l (no operation mixes lanes, so a frame's values do not depend on its lane).
  std::vector<V8d> f(static_cast<size_t>(win)), ac(static_cast<size_t>(win));
  std::vector<double> sum(static_cast<size_t>(win), 0.0);
  const double tiny = std::numeric_limits<double>::min();
  for (int t0 = 0; t0 < n; t0 += kLanes) {
    const int lanes = std::min(kLanes, n - t0);
    for (int i = 0; i < win; ++i) {
      for (int l = 0; l < kLanes; ++l) f[i][l] = l < lanes ? padded[t0 + l + i] * window[i] : 0.0;
    }
    Autocorrelation()(reinterpret_cast<const V8dU*>(f.data()), win,
                      reinterpret_cast<V8dU*>(ac.data()));
    // util.normalize(norm=inf, axis=0): divide by max |r|; frames below tiny stay unscaled.
    for (int l = 0; l < lanes; ++l) {
      double peak = 0;
      for (int k = 0; k < win; ++k) peak = std::max(peak, std::abs(ac[k][l]));
      if (peak < tiny) {
        for (int k = 0; k < win; ++k) sum[k] += ac[k][l];
      } else {
        for (int k = 0; k < win; ++k) sum[k] += ac[k][l] / peak;
      }
    }
  }
  std::vector<double> mean(win);
  for (int k = 0; k < win; ++k) mean[k] = sum[k] / n;
  return mean;
}

StatusOr<double> EstimateTempo(std::span<const float> onset_env, double sr, int hop,
                               double start_bpm) {
  if (!(start_bpm > 0) || !std::isfinite(start_bpm)) {
    return InvalidArgumentError("tempo: start_bpm must be positive and finite, got " +
                                std::to_string(start_bpm));
  }
  StatusOr<std::vector<double>> tg = MeanTempogram(onset_env, sr, hop);
  if (!tg.ok()) return tg.status();
  const int win = static_cast<int>(tg->size());
  // tempo_frequencies: bpm[0] = inf, bpm[k] = 60 * sr / (hop * k).
  auto bpm_of = [&](int k) { return 60.0 * sr / (hop * static_cast<double>(k)); };
  // Lags before the first one slower than max_tempo get a -inf prior (lag 0 is inf BPM).
  int first_allowed = win;
  for (int k = 1; k < win; ++k) {
    if (bpm_of(k) < kTempoMaxBpm) {
      first_allowed = k;
      break;
    }
  }
  if (first_allowed == win) {
    return InvalidArgumentError("tempo: no autocorrelation lag is slower than " +
                                std::to_string(kTempoMaxBpm) + " BPM (window " +
                                std::to_string(win) + " frames)");
  }
  const double log_start = std::log2(start_bpm);
  int best = first_allowed;
  double best_score = -std::numeric_limits<double>::infinity();
  for (int k = first_allowed; k < win; ++k) {
    const double z = (std::log2(bpm_of(k)) - log_start) / kTempoStdBpm;
    const double score = std::log1p(1e6 * (*tg)[k]) - 0.5 * z * z;
    if (score > best_score) {  // np.argmax: the first maximum wins
      best_score = score;
      best = k;
    }
  }
  return bpm_of(best);
}

}  // namespace lodge::beat
