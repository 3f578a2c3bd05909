// librosa 0.7.2 beat_track ("old" tracker); see beat_track.h.
#include "common/beat/beat_track.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "common/beat/tempo.h"

namespace lodge::beat {
namespace {

// scipy.signal.hann(5) (symmetric): the trim smoothing kernel of __trim_beats.
constexpr double kTrimKernel[5] = {0.0, 0.5, 1.0, 0.5, 0.0};
// __beat_local_score: the Gaussian is exp(-0.5 * (k * 32 / P)^2).
constexpr double kLocalScoreWidth = 32.0;
// __beat_track_dp: frames scoring below 1% of max(L) before the first beat start no chain.
constexpr double kFirstBeatFraction = 0.01;

// np.median (mean of the two middle values for an even count).
double Median(std::vector<double> v) {
  const size_t n = v.size();
  std::nth_element(v.begin(), v.begin() + n / 2, v.end());
  const double hi = v[n / 2];
  if (n % 2 == 1) return hi;
  const double lo = *std::max_element(v.begin(), v.begin() + n / 2);
  return (lo + hi) / 2.0;
}

// __normalize_onsets: env / std(env, ddof=1) when std > 0. numpy computes this in float32 (the
// envelope's dtype); the std is computed in double and rounded to float32 here.
std::vector<float> NormalizeOnsets(std::span<const float> env) {
  const size_t n = env.size();
  std::vector<float> out(env.begin(), env.end());
  if (n < 2) return out;  // ddof=1 std of one value is nan: numpy leaves the envelope as is
  double mean = 0;
  for (float v : env) mean += v;
  mean /= static_cast<double>(n);
  double ss = 0;
  for (float v : env) ss += (v - mean) * (v - mean);
  const auto norm = static_cast<float>(std::sqrt(ss / static_cast<double>(n - 1)));
  if (norm > 0) {
    for (size_t i = 0; i < n; ++i) out[i] = env[i] / norm;
  }
  return out;
}

// __beat_local_score: 'same' convolution with the Gaussian window of half-width P.
std::vector<double> LocalScore(std::span<const float> env, int period) {
  const std::vector<float> x = NormalizeOnsets(env);
  std::vector<double> g(2 * period + 1);
  for (int k = -period; k <= period; ++k) {
    const double z = k * kLocalScoreWidth / period;
    g[k + period] = std::exp(-0.5 * z * z);
  }
  const int n = static_cast<int>(x.size());
  std::vector<double> score(n, 0.0);
  for (int i = 0; i < n; ++i) {
    const int lo = std::max(0, i - period);
    const int hi = std::min(n - 1, i + period);
    double acc = 0;
    for (int j = lo; j <= hi; ++j) acc += static_cast<double>(x[j]) * g[j - i + period];
    score[i] = acc;
  }
  return score;
}

}  // namespace

StatusOr<std::vector<int64_t>> TrackBeatsAtTempo(std::span<const float> onset_env, double sr,
                                                 int hop, double bpm, double tightness, bool trim) {
  if (!(bpm > 0) || !std::isfinite(bpm)) {
    return InvalidArgumentError("beat_track: bpm must be positive, got " + std::to_string(bpm));
  }
  if (!(tightness > 0) || !std::isfinite(tightness)) {
    return InvalidArgumentError("beat_track: tightness must be positive, got " +
                                std::to_string(tightness));
  }
  if (!(sr > 0) || hop <= 0) {
    return InvalidArgumentError("beat_track: sample rate and hop must be positive");
  }
  if (onset_env.empty()) return InvalidArgumentError("beat_track: empty onset envelope");
  // period = round(60 * fft_res / bpm) with Python's round-half-even.
  const double fft_res = sr / hop;
  const int period = static_cast<int>(std::nearbyint(60.0 * fft_res / bpm));
  if (period < 1) {
    return InvalidArgumentError("beat_track: tempo " + std::to_string(bpm) +
                                " BPM is faster than one beat per frame");
  }
  const std::vector<double> local = LocalScore(onset_env, period);
  const int n = static_cast<int>(local.size());

  // __beat_track_dp. Offsets d = -2P .. -round(P/2) (np.round: half-even).
  const int d_first = -2 * period;
  const int d_last = -static_cast<int>(std::nearbyint(period / 2.0));
  const int n_off = d_last - d_first + 1;
  std::vector<double> txwt(n_off);
  for (int m = 0; m < n_off; ++m) {
    const double r = std::log(-static_cast<double>(d_first + m) / period);
    txwt[m] = -tightness * (r * r);
  }
  const double first_beat_threshold =
      kFirstBeatFraction * *std::max_element(local.begin(), local.end());
  std::vector<double> cumscore(n, 0.0);
  std::vector<int64_t> backlink(n, 0);
  bool first_beat = true;
  for (int i = 0; i < n; ++i) {
    int best_m = 0;
    double best = -std::numeric_limits<double>::infinity();
    for (int m = 0; m < n_off; ++m) {
      const int j = i + d_first + m;
      const double c = txwt[m] + (j >= 0 ? cumscore[j] : 0.0);
      if (c > best) {  // np.argmax: first maximum (the farthest predecessor wins ties)
        best = c;
        best_m = m;
      }
    }
    cumscore[i] = local[i] + best;
    if (first_beat && local[i] < first_beat_threshold) {
      backlink[i] = -1;
    } else {
      backlink[i] = i + d_first + best_m;
      first_beat = false;
    }
  }

  // __last_beat: util.localmax (edge padding: index 0 never, the last index if it rises).
  std::vector<char> is_max(n, 0);
  std::vector<double> max_scores;
  for (int i = 0; i < n; ++i) {
    const double prev = cumscore[i > 0 ? i - 1 : 0];
    const double next = cumscore[i + 1 < n ? i + 1 : i];
    if (cumscore[i] > prev && cumscore[i] >= next) {
      is_max[i] = 1;
      max_scores.push_back(cumscore[i]);
    }
  }
  // librosa raises here (median of nothing); too short or flat an envelope has no beats.
  if (max_scores.empty()) return std::vector<int64_t>{};
  const double med = Median(max_scores);
  int last = -1;
  for (int i = n - 1; i >= 0; --i) {
    const double v = is_max[i] ? cumscore[i] * 2.0 : 0.0;
    if (v > med) {
      last = i;
      break;
    }
  }
  if (last < 0) return std::vector<int64_t>{};

  std::vector<int64_t> beats{last};
  while (backlink[beats.back()] >= 0) beats.push_back(backlink[beats.back()]);
  std::reverse(beats.begin(), beats.end());

  // __trim_beats: smooth L at the beats with hann(5), keep beats[min(valid) : max(valid)).
  const int nb = static_cast<int>(beats.size());
  std::vector<double> smooth(nb, 0.0);
  for (int k = 0; k < nb; ++k) {
    double acc = 0;
    for (int j = -2; j <= 2; ++j) {
      if (k + j >= 0 && k + j < nb) acc += local[beats[k + j]] * kTrimKernel[j + 2];
    }
    smooth[k] = acc;
  }
  double threshold = 0.0;
  if (trim) {
    double ms = 0;
    for (double s : smooth) ms += s * s;
    threshold = 0.5 * std::sqrt(ms / nb);
  }
  int first_valid = -1;
  int last_valid = -1;
  for (int k = 0; k < nb; ++k) {
    if (smooth[k] > threshold) {
      if (first_valid < 0) first_valid = k;
      last_valid = k;
    }
  }
  if (first_valid < 0) return std::vector<int64_t>{};  // librosa raises (min of nothing)
  return std::vector<int64_t>(beats.begin() + first_valid, beats.begin() + last_valid);
}

StatusOr<BeatTrackResult> BeatTrack(std::span<const float> onset_env, double sr, int hop,
                                    double start_bpm, double tightness, bool trim) {
  if (onset_env.empty()) return InvalidArgumentError("beat_track: empty onset envelope");
  for (size_t i = 0; i < onset_env.size(); ++i) {
    if (!std::isfinite(onset_env[i])) {
      return InvalidArgumentError("beat_track: onset envelope value " + std::to_string(i) +
                                  " is not finite");
    }
  }
  BeatTrackResult result;
  // librosa: `if not onset_envelope.any(): return (0, [])`.
  if (std::all_of(onset_env.begin(), onset_env.end(), [](float v) { return v == 0.0f; })) {
    return result;
  }
  StatusOr<double> tempo = EstimateTempo(onset_env, sr, hop, start_bpm);
  if (!tempo.ok()) return tempo.status().WithContext("beat_track");
  result.tempo = *tempo;
  StatusOr<std::vector<int64_t>> beats =
      TrackBeatsAtTempo(onset_env, sr, hop, result.tempo, tightness, trim);
  if (!beats.ok()) return beats.status();
  result.beat_frames = std::move(*beats);
  return result;
}

}  // namespace lodge::beat
