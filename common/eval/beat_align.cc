#include "common/eval/beat_align.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/audio/audio_file.h"
#include "common/audio/resample.h"
#include "common/base/check.h"
#include "common/base/npy.h"
#include "common/beat/beat_track.h"
#include "common/beat/tempo.h"
#include "common/features/music_features.h"
#include "common/features/onset.h"

namespace lodge::eval {
namespace {

// numpy pairwise_sum for a float32 row of n < 128 values (8 accumulators, then the tail).
float PairwiseSumSmall(const float* a, int n) {
  if (n < 8) {
    float s = 0.0f;
    for (int i = 0; i < n; ++i) s += a[i];
    return s;
  }
  float r[8];
  for (int k = 0; k < 8; ++k) r[k] = a[k];
  int i = 8;
  for (; i < n - (n % 8); i += 8)
    for (int k = 0; k < 8; ++k) r[k] += a[i + k];
  float s = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
  for (; i < n; ++i) s += a[i];
  return s;
}

// scipy.ndimage 'reflect' index (half-sample symmetric: ... c b a | a b c ...).
int64_t Reflect(int64_t i, int64_t n) {
  const int64_t period = 2 * n;
  i %= period;
  if (i < 0) i += period;
  return i < n ? i : period - 1 - i;
}

}  // namespace

std::vector<float> MeanJointSpeed(const Joints& joints) {
  LODGE_CHECK(joints.frames >= 2, "MeanJointSpeed needs at least 2 frames");
  std::vector<float> v(joints.frames - 1);
  std::vector<float> speed(joints.joints);
  for (int64_t t = 0; t + 1 < joints.frames; ++t) {
    for (int j = 0; j < joints.joints; ++j) {
      const float* a = joints.at(t + 1, j);
      const float* b = joints.at(t, j);
      const float dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
      speed[j] = std::sqrt(dx * dx + dy * dy + dz * dz);
    }
    if (joints.joints < 128) {
      v[t] = PairwiseSumSmall(speed.data(), joints.joints) / static_cast<float>(joints.joints);
    } else {
      double s = 0;
      for (float x : speed) s += x;
      v[t] = static_cast<float>(s / joints.joints);
    }
  }
  return v;
}

std::vector<float> GaussianSmooth(const std::vector<float>& x, double sigma) {
  const int radius = static_cast<int>(kGaussianTruncate * sigma + 0.5);
  std::vector<double> w(2 * radius + 1);
  double sum = 0;
  for (int k = -radius; k <= radius; ++k) {
    w[k + radius] = std::exp(-0.5 / (sigma * sigma) * static_cast<double>(k * k));
    sum += w[k + radius];
  }
  for (double& v : w) v /= sum;
  const int64_t n = static_cast<int64_t>(x.size());
  std::vector<float> out(n);
  for (int64_t i = 0; i < n; ++i) {
    // scipy NI_Correlate1D, symmetric weights: w0 x[i] + sum_k w_k (x[i+k] + x[i-k]).
    double acc = static_cast<double>(x[i]) * w[radius];
    for (int k = radius; k >= 1; --k)
      acc += (static_cast<double>(x[Reflect(i - k, n)]) + x[Reflect(i + k, n)]) * w[radius - k];
    out[i] = static_cast<float>(acc);
  }
  return out;
}

std::vector<int64_t> MotionBeats(const Joints& joints) {
  const std::vector<float> s = GaussianSmooth(MeanJointSpeed(joints), kBasSmoothSigma);
  std::vector<int64_t> beats;
  for (size_t t = 1; t + 1 < s.size(); ++t)
    if (s[t] < s[t - 1] && s[t] < s[t + 1]) beats.push_back(static_cast<int64_t>(t));
  return beats;
}

StatusOr<double> BeatAlignScore(const std::vector<int64_t>& music_beats,
                                const std::vector<int64_t>& motion_beats) {
  if (music_beats.empty()) return FailedPreconditionError("BAS: the music has no beats");
  if (motion_beats.empty()) return FailedPreconditionError("BAS: the motion has no beats");
  double ba = 0;
  for (int64_t b : music_beats) {
    int64_t best = std::numeric_limits<int64_t>::max();
    for (int64_t m : motion_beats) best = std::min(best, (m - b) * (m - b));
    ba += std::exp(-static_cast<double>(best) / 2 / kBasBeatSigma2);
  }
  return ba / static_cast<double>(music_beats.size());
}

std::vector<int64_t> TruncateBeats(const std::vector<int64_t>& beats, int64_t length) {
  std::vector<int64_t> out;
  for (int64_t b : beats)
    if (b < length) out.push_back(b);
  return out;
}

StatusOr<std::vector<int64_t>> MusicBeatsLodge(const std::string& song_path) {
  LODGE_ASSIGN_OR_RETURN(audio::MonoAudio mono, audio::DecodeMono(song_path));
  LODGE_ASSIGN_OR_RETURN(
      std::vector<float> y,
      audio::LibrosaResample(mono.samples.data(), static_cast<int64_t>(mono.samples.size()),
                             mono.sample_rate, features::kSampleRate));
  auto fail = [&](const Status& s) { return s.WithContext(song_path); };
  auto env = features::OnsetStrength(y, features::kSampleRate);
  if (!env.ok()) return fail(env.status());
  // tempo(y=data): librosa's default sr (22050) for samples that are at 15360 (upstream bug).
  auto env_22050 = features::OnsetStrength(y, features::kTempoSampleRate);
  if (!env_22050.ok()) return fail(env_22050.status());
  auto start_bpm = beat::EstimateTempo(*env_22050, features::kTempoSampleRate, features::kHopLength,
                                       features::kTempoPriorBpm);
  if (!start_bpm.ok()) return fail(start_bpm.status());
  auto beats = beat::BeatTrack(*env, features::kSampleRate, features::kHopLength, *start_bpm,
                               features::kBeatTightness);
  if (!beats.ok()) return fail(beats.status());
  return beats->beat_frames;
}

StatusOr<std::vector<int64_t>> MusicBeatsFromFeatures(const std::string& features_npy) {
  LODGE_ASSIGN_OR_RETURN(NpyArray a, ReadNpy(features_npy));
  if (a.shape.size() != 2 || a.shape[1] != features::kFeatureDim)
    return InvalidArgumentError(features_npy + ": expected music features of shape (T, 35), got " +
                                a.ShapeString());
  const std::vector<double> v = a.ToDouble();
  std::vector<int64_t> beats;
  for (int64_t t = 0; t < a.shape[0]; ++t)
    if (v[t * features::kFeatureDim + features::kColBeat] != 0) beats.push_back(t);
  return beats;
}

}  // namespace lodge::eval
