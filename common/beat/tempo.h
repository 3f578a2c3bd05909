// Global tempo estimate from an onset-strength envelope, equal to librosa 0.7.2
// `beat.tempo(onset_envelope=env, sr, hop_length, start_bpm, std_bpm=1, ac_size=8,
// max_tempo=320, aggregate=np.mean)` (spec features-metrics.md §2.7; the function is
// unchanged from 0.7.2 to 0.11).
//
// Algorithm: the onset autocorrelation tempogram (window win = floor(int(8 s * sr) / hop)
// frames, linear-ramp padding of win/2, periodic Hann, full linear autocorrelation, each frame
// divided by its max), averaged over frames, weighted by a log-normal prior (std 1 octave around
// start_bpm, lags faster than 320 BPM excluded); the BPM of the best lag k is 60*sr/(hop*k).
//
// Inputs: the envelope as float32 values (librosa's onset_strength output, length T frames).
// Hand-written (no library offers librosa's tempogram); the autocorrelation is a direct O(T*win^2)
// product-sum, exact to the FFT form up to rounding (win is 240 at 15360 Hz / hop 512, 344 at
// 22050 Hz), computed for 8 frames at once in SIMD lanes.
// Thread-safety: pure functions.
#ifndef LODGE_COMMON_BEAT_TEMPO_H_
#define LODGE_COMMON_BEAT_TEMPO_H_

#include <span>
#include <vector>

#include "common/base/status.h"

namespace lodge::beat {

// librosa.beat.tempo defaults (0.7.2, spec §2.7).
inline constexpr double kTempoStdBpm = 1.0;     // std of the log2-BPM prior, octaves
inline constexpr double kTempoAcSizeSec = 8.0;  // autocorrelation window, seconds
inline constexpr double kTempoMaxBpm = 320.0;   // lags faster than this are excluded
inline constexpr double kDefaultStartBpm = 120.0;

// Autocorrelation window length in frames: floor(int(ac_size * sr) / hop) (librosa
// time_to_frames). 240 at sr 15360 / hop 512, 344 at 22050 / 512.
int TempogramWindow(double sr, int hop);

// The frame-averaged, max-normalised onset autocorrelation (librosa `tempogram` then mean over
// frames): TempogramWindow(sr, hop) lags, lag 0 first. Errors: empty/non-finite envelope,
// non-positive sr or hop.
StatusOr<std::vector<double>> MeanTempogram(std::span<const float> onset_env, double sr, int hop);

// The tempo estimate in BPM. Errors: as MeanTempogram, and start_bpm <= 0 or non-finite.
StatusOr<double> EstimateTempo(std::span<const float> onset_env, double sr, int hop,
                               double start_bpm = kDefaultStartBpm);

}  // namespace lodge::beat

#endif  // LODGE_COMMON_BEAT_TEMPO_H_
