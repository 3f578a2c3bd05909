#include "common/features/music_features.h"

#include <cmath>
#include <filesystem>
#include <thread>

#include "common/audio/audio_file.h"
#include "common/audio/resample.h"
#include "common/audio/stft.h"
#include "common/base/huge_pages.h"
#include "common/beat/beat_track.h"
#include "common/beat/tempo.h"
#include "common/chroma/chroma_cens.h"
#include "common/chroma/tuning.h"
#include "common/features/mel.h"
#include "common/features/onset.h"
#include "common/features/spectral.h"

namespace lodge::features {
namespace {

constexpr int kNFft = 2048;  // librosa stft default, used by every block

// The start_bpm fallback: tempo(y=load(path)) at 22050 Hz with librosa's defaults.
struct TempoBranch {
  Status status;
  double bpm = 0;
  std::vector<float> env;
};

// num_threads: the 22050 Hz STFT frames are split over that many threads (same result).
TempoBranch RunTempoBranch(std::span<const float> mono, int sample_rate, int num_threads) {
  TempoBranch out;
  const auto n_mono = static_cast<int64_t>(mono.size());
  HugeBuffer<float> y(
      static_cast<size_t>(audio::LibrosaResampledLength(n_mono, sample_rate, kTempoSampleRate)));
  if (Status st = audio::LibrosaResampleInto(mono.data(), n_mono, sample_rate, kTempoSampleRate,
                                             false, {}, y.data());
      !st.ok()) {
    out.status = st.WithContext("start_bpm load at 22050 Hz");
    return out;
  }
  // default hop 512, fmax 11025 (= sr/2 here)
  OnsetStrengthOptions oo;
  oo.num_threads = num_threads;
  auto env = OnsetStrength(std::span<const float>(y.data(), y.size()), kTempoSampleRate, oo);
  if (!env.ok()) {
    out.status = env.status().WithContext("start_bpm onset envelope at 22050 Hz");
    return out;
  }
  out.env = *std::move(env);
  auto bpm = beat::EstimateTempo(out.env, kTempoSampleRate, kHopLength, kTempoPriorBpm);
  if (!bpm.ok()) {
    out.status = bpm.status().WithContext("start_bpm tempo at 22050 Hz");
    return out;
  }
  out.bpm = *bpm;
  return out;
}

std::string StemOf(const std::string& name) { return std::filesystem::path(name).stem().string(); }

}  // namespace

StatusOr<LibrosaCompat> ParseLibrosaCompat(std::string_view text) {
  if (text == "0.7.2") return LibrosaCompat::k0_7_2;
  if (text == "0.8.1" || text == "0.9.2" || text == "0.10.1" || text == "0.10.2" ||
      text == "0.10.2.post1" || text == "0.11.0") {
    return UnimplementedError(
        "--librosa-compat " + std::string(text) +
        ": only 0.7.2 (the version LODGE's models were trained with) is implemented");
  }
  return InvalidArgumentError("--librosa-compat: unknown librosa version '" + std::string(text) +
                              "' (supported: 0.7.2)");
}

const char* LibrosaCompatName(LibrosaCompat) { return "0.7.2"; }

std::optional<double> StartBpmFromAistName(std::string_view stem) {
  // EDGE/FineDance _get_tempo: token 4 of name.split("_"), exactly 4 characters "mXXd".
  size_t pos = 0;
  for (int i = 0; i < 4; ++i) {
    pos = stem.find('_', pos);
    if (pos == std::string_view::npos) return std::nullopt;
    ++pos;
  }
  const size_t end = stem.find('_', pos);
  const std::string_view tok = stem.substr(pos, end == std::string_view::npos ? end : end - pos);
  if (tok.size() != 4 || tok[3] < '0' || tok[3] > '9') return std::nullopt;
  const std::string_view g = tok.substr(0, 3);
  const int d = tok[3] - '0';
  for (const char* genre : {"mBR", "mPO", "mLO", "mMH", "mLH", "mWA", "mKR", "mJS", "mJB"}) {
    if (g == genre) return 80.0 + 10.0 * d;
  }
  if (g == "mHO") return 110.0 + 5.0 * d;
  return std::nullopt;
}

namespace {

// The input checks: a positive rate, samples present and finite, at least min_duration_s long.
Status CheckSamples(std::span<const float> mono, int sample_rate,
                    const MusicFeatureOptions& options, const std::string& ctx) {
  if (sample_rate <= 0) {
    return InvalidArgumentError(ctx + ": invalid sample rate " + std::to_string(sample_rate));
  }
  if (mono.empty()) return InvalidArgumentError(ctx + ": no audio samples");
  for (size_t i = 0; i < mono.size(); ++i) {
    if (!std::isfinite(mono[i])) {
      return InvalidArgumentError(ctx + ": non-finite sample at index " + std::to_string(i));
    }
  }
  const double duration = static_cast<double>(mono.size()) / sample_rate;
  if (duration < options.min_duration_s) {
    return FailedPreconditionError(ctx + ": audio is too short (" + std::to_string(duration) +
                                   " s; at least " + std::to_string(options.min_duration_s) +
                                   " s needed)");
  }
  return OkStatus();
}

// start_bpm from the option or the AIST++ name rule (nullopt: the 22050 Hz tempo branch decides);
// sets out->start_bpm_source accordingly.
std::optional<double> KnownStartBpm(const MusicFeatureOptions& options, const std::string& name,
                                    MusicFeatures* out) {
  if (options.start_bpm > 0) {
    out->start_bpm_source = "option";
    return options.start_bpm;
  }
  if (!options.aist_name_rule) return std::nullopt;
  std::optional<double> bpm = StartBpmFromAistName(StemOf(name));
  if (bpm) out->start_bpm_source = "aist_name";
  return bpm;
}

// librosa.load(sr=15360) into huge-page scratch (LibrosaResampleInto: LibrosaResample's values).
StatusOr<HugeBuffer<float>> LoadAt15360(std::span<const float> mono, int sample_rate,
                                        int num_threads) {
  audio::ResampleOptions ro;
  ro.filter = audio::ResampleFilter::kKaiserBest;
  ro.num_threads = num_threads;
  const auto n_mono = static_cast<int64_t>(mono.size());
  HugeBuffer<float> y(
      static_cast<size_t>(audio::LibrosaResampledLength(n_mono, sample_rate, kSampleRate)));
  LODGE_RETURN_IF_ERROR(audio::LibrosaResampleInto(mono.data(), n_mono, sample_rate, kSampleRate,
                                                   false, ro, y.data()));
  return y;
}

// One |STFT| (n_fft 2048, hop 512) consumed block by block: squared (float32, exactly as
// PowerSpectrogram(power 2) computes it) for the onset and MFCC mel projections, and as is for
// chroma_cens's tuning estimate. Sets out->onset_env and out->mfcc; returns the tuning.
StatusOr<double> SpectralFeatures(std::span<const float> y, int threads, MusicFeatures* out) {
  audio::StftOptions so;
  so.n_fft = kNFft;
  so.hop_length = kHopLength;
  OnsetStrengthOptions oo;  // fmax 11025: the 0.7.2 quirk
  MelOptions onset_mo;
  onset_mo.fmax = oo.fmax;
  LODGE_ASSIGN_OR_RETURN(MatrixRM onset_fb, MelFilterbank(kSampleRate, kNFft, onset_mo));
  LODGE_ASSIGN_OR_RETURN(MatrixRM mfcc_fb, MelFilterbank(kSampleRate, kNFft));  // sr/2
  const MelProjector onset_mel(std::move(onset_fb)), mfcc_mel(std::move(mfcc_fb));
  const auto n_y = static_cast<int64_t>(y.size());
  const int stft_threads = audio::MagnitudeWorkers(n_y, so, threads);
  std::vector<chroma::TuningEstimator> tuning(
      static_cast<size_t>(stft_threads), chroma::TuningEstimator(kSampleRate, kNFft, kNumChroma));
  const int nb = kNFft / 2 + 1;
  const int64_t frames = audio::NumStftFrames(n_y, so);
  HugeBuffer<float> onset_buf(static_cast<size_t>(frames * onset_mel.n_mels()));
  HugeBuffer<float> mfcc_buf(static_cast<size_t>(frames * mfcc_mel.n_mels()));
  Eigen::Map<MatrixRM> onset_db(onset_buf.data(), frames, onset_mel.n_mels());
  Eigen::Map<MatrixRM> mfcc_db(mfcc_buf.data(), frames, mfcc_mel.n_mels());
  LODGE_RETURN_IF_ERROR(audio::ForEachMagnitudeBlock(
      y.data(), n_y, so,
      [&](int worker, int64_t t0, int count, const float* lanes) {
        onset_mel.ApplyLanes(lanes, count, /*square=*/true, onset_db.row(t0).data(),
                             onset_mel.n_mels());
        mfcc_mel.ApplyLanes(lanes, count, /*square=*/true, mfcc_db.row(t0).data(),
                            mfcc_mel.n_mels());
        for (int l = 0; l < count; ++l) {
          tuning[worker].AddFrame(lanes + l, nb, audio::kMagnitudeBlock);
        }
      },
      stft_threads));
  for (int w = 1; w < stft_threads; ++w) tuning[0].Merge(tuning[w]);
  PowerToDb(onset_db);
  out->onset_env = OnsetStrengthFromDb(onset_db, oo);
  PowerToDb(mfcc_db);
  out->mfcc = Mfcc(mfcc_db, kNumMfcc);
  return tuning[0].Estimate();
}

// The (T, 35) matrix from the blocks (every block has T = 1 + N / hop frames), cut to max_frames.
Status AssembleFeatures(int64_t max_frames, const std::string& ctx, MusicFeatures* out) {
  const int64_t t_frames = static_cast<int64_t>(out->onset_env.size());
  if (out->mfcc.rows() != t_frames || out->chroma.rows() != t_frames ||
      out->chroma.cols() != kNumChroma) {
    return InternalError(ctx + ": block frame counts disagree (onset " + std::to_string(t_frames) +
                         ", mfcc " + std::to_string(out->mfcc.rows()) + ", chroma " +
                         std::to_string(out->chroma.rows()) + ")");
  }
  const int64_t keep = max_frames > 0 ? std::min(max_frames, t_frames) : t_frames;
  MatrixRMd& feat = out->feat;
  feat = MatrixRMd::Zero(keep, kFeatureDim);
  for (int64_t t = 0; t < keep; ++t) {
    feat(t, kColOnsetEnv) = out->onset_env[t];
    for (int k = 0; k < kNumMfcc; ++k) feat(t, kColMfcc + k) = out->mfcc(t, k);
    for (int k = 0; k < kNumChroma; ++k) feat(t, kColChroma + k) = out->chroma(t, k);
  }
  for (int64_t f : out->peak_frames)
    if (f >= 0 && f < keep) feat(f, kColPeak) = 1.0;
  for (int64_t f : out->beat_frames)
    if (f >= 0 && f < keep) feat(f, kColBeat) = 1.0;
  for (Eigen::Index i = 0; i < feat.size(); ++i) {
    if (!std::isfinite(feat.data()[i])) {
      return InternalError(ctx + ": non-finite feature value at frame " +
                           std::to_string(i / kFeatureDim) + ", column " +
                           std::to_string(i % kFeatureDim));
    }
  }
  return OkStatus();
}

}  // namespace

StatusOr<MusicFeatures> ComputeMusicFeaturesFromSamples(std::span<const float> mono,
                                                        int sample_rate, const std::string& name,
                                                        const MusicFeatureOptions& options) {
  const std::string ctx = "music features of " + name;
  LODGE_RETURN_IF_ERROR(CheckSamples(mono, sample_rate, options, ctx));
  MusicFeatures out;
  out.native_sample_rate = sample_rate;
  std::optional<double> start_bpm = KnownStartBpm(options, name, &out);

  // Branch B (the start_bpm fallback at 22050 Hz) on its own thread beside branch A (everything
  // at 15360 Hz). The data-parallel stages after the two loads (STFT frames of both branches,
  // CQT halvings and octaves) use all threads even while the other branch runs, so that a core
  // left idle by one branch works on the other (results do not depend on the split).
  const int threads = std::max(1, options.num_threads);
  const bool need_tempo = !start_bpm.has_value();
  const bool parallel = need_tempo && threads >= 2;
  TempoBranch tempo;
  std::jthread tempo_thread;
  if (parallel) {
    tempo_thread = std::jthread([&] { tempo = RunTempoBranch(mono, sample_rate, threads); });
  }

  StatusOr<HugeBuffer<float>> y_buf = LoadAt15360(mono, sample_rate, parallel ? 1 : threads);
  if (!y_buf.ok()) return y_buf.status().WithContext(ctx + ": load at 15360 Hz");
  const std::span<const float> y(y_buf->data(), y_buf->size());
  out.num_samples = static_cast<int64_t>(y.size());
  out.duration_s = static_cast<double>(y.size()) / kSampleRate;

  StatusOr<double> tuning = SpectralFeatures(y, threads, &out);
  if (!tuning.ok()) return tuning.status().WithContext(ctx);
  auto chroma = chroma::ChromaCensWithTuning(y, kSampleRate, kHopLength, *tuning, threads);
  if (!chroma.ok()) return chroma.status().WithContext(ctx);
  out.chroma = *std::move(chroma);
  auto peaks = OnsetDetect(out.onset_env, kSampleRate, kHopLength);
  if (!peaks.ok()) return peaks.status().WithContext(ctx);
  out.peak_frames = *std::move(peaks);

  if (need_tempo) {
    if (parallel) {
      tempo_thread.join();
    } else {
      tempo = RunTempoBranch(mono, sample_rate, threads);
    }
    if (!tempo.status.ok()) return tempo.status.WithContext(ctx);
    start_bpm = tempo.bpm;
    out.start_bpm_source = "tempo_22050";
    out.onset_env_22050 = std::move(tempo.env);
  }
  out.start_bpm = *start_bpm;
  auto beats =
      beat::BeatTrack(out.onset_env, kSampleRate, kHopLength, out.start_bpm, kBeatTightness);
  if (!beats.ok()) return beats.status().WithContext(ctx);
  out.tempo_bpm = beats->tempo;
  out.beat_frames = std::move(beats->beat_frames);
  LODGE_RETURN_IF_ERROR(AssembleFeatures(options.max_frames, ctx, &out));
  return out;
}

StatusOr<MusicFeatures> ComputeMusicFeatures(const std::string& path,
                                             const MusicFeatureOptions& options) {
  audio::DecodeOptions decode;
  decode.num_threads = options.num_threads;
  LODGE_ASSIGN_OR_RETURN(audio::MonoAudio mono, audio::DecodeMono(path, decode));
  return ComputeMusicFeaturesFromSamples(mono.samples, mono.sample_rate, path, options);
}

}  // namespace lodge::features
