// The 35-dim LODGE/FineDance/EDGE music feature of a song (spec features-metrics.md §1), equal
// to librosa 0.7.2 (the version the released LODGE models were trained with):
//
//   y   = load(path, sr=15360)               decode (libsndfile) + mono + resampy kaiser_best
//   env = onset_strength(y, sr)               column 0
//   mfcc(y, sr, n_mfcc=20)                    columns 1..20
//   chroma_cens(y, sr, hop 512, n_chroma 12)  columns 21..32   (lodge::chroma)
//   onset_detect(env.copy()) one-hot          column 33
//   beat_track(env, sr, hop 512, start_bpm, tightness 100) one-hot   column 34 (lodge::beat)
//
// start_bpm: an AIST++ file name (`*_*_*_*_mXXd_*`) gives 80 + 10 d (BR PO LO MH LH WA KR JS JB)
// or 110 + 5 d (HO); any other name (FineDance `001.wav`, user songs) falls back, as the official
// code does, to tempo(y=load(path)) — a second load at librosa's default 22050 Hz, its onset
// envelope and the global tempo with the default prior (120 BPM).
// Frames: T = 1 + N / 512 for N samples at 15360 Hz; frame t <-> t / 30 s.
//
// Layout: MusicFeatures::feat is (T, 35) row-major float64, as 0.7.2's concatenation is float64
// (env/mfcc values are float32-rounded, chroma float64); ToFloat32() gives the (T, 35) float32
// the models consume. Columns: kColOnsetEnv, kColMfcc.., kColChroma.., kColPeak, kColBeat.
//
// Parallelism (num_threads >= 2): the file is decoded in parts where seeking is exact
// (audio_file.h), then the 22050 Hz start_bpm branch (resample, onset envelope, tempo) runs on
// a second thread next to the 15360 Hz branch; the data-parallel stages after the two loads
// (both branches' STFT frames, the CQT halvings and octave responses) are split over
// num_threads threads as well; without the start_bpm branch the 15360 Hz resampling is split
// too. Results do not depend on
// the thread count (tested).
// One |STFT| (n_fft 2048, hop 512) at 15360 Hz, consumed 8 frames at a time, serves the onset
// mel (fmax 11025), the MFCC mel (fmax 7680) and chroma_cens's tuning estimate.
// Thread safety: reentrant; every call owns its buffers.
// This is the one entry point `lodge features`, `lodge generate` and the coordinator call.
#ifndef LODGE_COMMON_FEATURES_MUSIC_FEATURES_H_
#define LODGE_COMMON_FEATURES_MUSIC_FEATURES_H_

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/base/status.h"
#include "common/base/tensor.h"

namespace lodge::features {

// LODGE dld/data/utils/audio.py: FPS 30, HOP_LENGTH 512, SR = FPS * HOP_LENGTH.
inline constexpr int kFps = 30;
inline constexpr int kHopLength = 512;
inline constexpr int kSampleRate = kFps * kHopLength;  // 15360
inline constexpr int kFeatureDim = 35;
inline constexpr int kNumMfcc = 20;
inline constexpr int kNumChroma = 12;
inline constexpr int kColOnsetEnv = 0;
inline constexpr int kColMfcc = 1;
inline constexpr int kColChroma = kColMfcc + kNumMfcc;    // 21
inline constexpr int kColPeak = kColChroma + kNumChroma;  // 33
inline constexpr int kColBeat = kColPeak + 1;             // 34
// librosa.load default rate (the start_bpm fallback load) and beat_track tightness (LODGE).
inline constexpr int kTempoSampleRate = 22050;
inline constexpr double kBeatTightness = 100.0;
inline constexpr double kTempoPriorBpm = 120.0;  // librosa beat.tempo start_bpm default

// Which librosa's numbers to reproduce. Only 0.7.2 is implemented.
enum class LibrosaCompat { k0_7_2 };
// "0.7.2" -> k0_7_2; other versions: Unimplemented naming the version; junk: InvalidArgument.
StatusOr<LibrosaCompat> ParseLibrosaCompat(std::string_view text);
const char* LibrosaCompatName(LibrosaCompat compat);

struct MusicFeatureOptions {
  LibrosaCompat compat = LibrosaCompat::k0_7_2;
  // > 0: use this start_bpm (skips the name rule and the 22050 Hz load).
  double start_bpm = 0;
  // Apply the AIST++ file-name rule for start_bpm (the official code always tries it).
  bool aist_name_rule = true;
  // Threads: 1 runs everything on the caller's thread; >= 2 runs the start_bpm branch beside.
  int num_threads = 2;
  // Keep at most this many frames (EDGE's feat[:150] of a 5 s slice); <= 0: all.
  int64_t max_frames = 0;
  // Shortest song accepted, seconds (shorter input is FailedPrecondition, naming the file).
  double min_duration_s = 0.5;
};

struct MusicFeatures {
  MatrixRMd feat;                // (T, 35) float64, column layout above
  std::vector<float> onset_env;  // (T) onset strength at 15360 Hz
  MatrixRM mfcc;                 // (T, 20)
  MatrixRMd chroma;              // (T, 12) chroma_cens
  std::vector<int64_t> peak_frames;
  std::vector<int64_t> beat_frames;
  double tempo_bpm = 0;                // beat_track's tempo at 30 fps
  double start_bpm = 0;                // the prior centre used for it
  std::string start_bpm_source;        // "option", "aist_name", "tempo_22050"
  std::vector<float> onset_env_22050;  // the fallback's envelope (empty otherwise)
  int native_sample_rate = 0;
  int64_t num_samples = 0;  // at 15360 Hz, after librosa's fix_length
  double duration_s = 0;    // num_samples / 15360

  int64_t num_frames() const { return feat.rows(); }
  MatrixRM ToFloat32() const { return feat.cast<float>(); }
};

// AIST++ rule: stem "gBR_sBM_cAll_d04_mBR0_ch01" -> 80 (token 4 = "mBR0"); nullopt otherwise.
std::optional<double> StartBpmFromAistName(std::string_view file_stem);

// From an audio file (any format libsndfile reads). Errors name the file.
StatusOr<MusicFeatures> ComputeMusicFeatures(const std::string& path,
                                             const MusicFeatureOptions& options = {});

// From a mono signal at `sample_rate` (resampled to 15360 and, for start_bpm, 22050 as
// librosa.load would). `name` is used for the AIST rule (its stem) and in error messages.
StatusOr<MusicFeatures> ComputeMusicFeaturesFromSamples(std::span<const float> mono,
                                                        int sample_rate, const std::string& name,
                                                        const MusicFeatureOptions& options = {});

}  // namespace lodge::features

#endif  // LODGE_COMMON_FEATURES_MUSIC_FEATURES_H_
