// Onset strength (spectral flux) and onset detection as librosa 0.7.2 computes them
// (spec features-metrics.md §2.5, §2.6).
//
// OnsetStrengthFromDb: S = dB mel spectrogram (T, n_mels), lag 1, max_size 1 (ref = S),
// aggregate = mean over the bands (float32, bands summed in order, / n_mels):
//   o[t] = mean_f max(0, S[t, f] - S[t - lag, f]), t = lag..T-1,
// then centre/shift: left-pad with lag + n_fft / (2 hop) zeros (3 at n_fft 2048, hop 512) and
// keep the first T values (the last two differences are dropped). float32, length T.
// OnsetStrength: the whole chain from a signal: power STFT (reflect pad) -> mel (fmax 11025 Hz
// in librosa 0.7.2, even at sr 15360 where bands 116..127 are empty but still averaged) -> dB;
// each |STFT| frame block is projected as it is computed (the power spectrogram is never
// stored).
//
// PeakPick: librosa 0.7.2 util.peak_pick: n is a peak iff x[n] == max(x[n - pre_max : n +
// post_max]) and x[n] >= mean(x[n - pre_avg : n + post_avg]) + delta (windows truncated at the
// ends; the interior mean is scipy's running uniform_filter1d, float64 running sum stored as
// float32, the truncated edge means are np.mean in float32), x[n] != 0, and at least `wait`
// frames after the previous peak.
// OnsetDetect: onset_detect(onset_envelope=copy of env): env - min, / max (float32), then
// PeakPick with the 0.7.2 defaults derived from sr/hop: pre_max = 0.03 sr // hop,
// post_max = 0.00 sr // hop + 1, pre_avg = 0.10 sr // hop, post_avg = 0.10 sr // hop + 1,
// wait = 0.03 sr // hop, delta 0.07 (at 15360/512: 0, 1, 3, 4, 0). All-zero envelope: no onsets.
//
// Hand-written: librosa's onset/peak rules exist in no Debian C/C++ library.
// Thread safety: pure functions.
#ifndef LODGE_COMMON_FEATURES_ONSET_H_
#define LODGE_COMMON_FEATURES_ONSET_H_

#include <cstdint>
#include <span>
#include <vector>

#include "common/base/status.h"
#include "common/base/tensor.h"

namespace lodge::features {

struct OnsetStrengthOptions {
  int n_fft = 2048;       // librosa default
  int hop_length = 512;   // librosa default (and LODGE's HOP_LENGTH)
  int n_mels = 128;       // melspectrogram default
  double fmax = 11025.0;  // librosa 0.7.2 onset_strength_multi: kwargs.setdefault('fmax', 11025.0)
  int lag = 1;            // librosa default
  bool center = true;     // librosa default
  int num_threads = 1;    // OnsetStrength: STFT frames split over threads (same result)
};

// From a float32 dB mel matrix (T, n_mels).
std::vector<float> OnsetStrengthFromDb(const Eigen::Ref<const MatrixRM>& db,
                                       const OnsetStrengthOptions& options = {});

// From a mono signal. Errors: empty or too-short signal, bad options (InvalidArgument).
StatusOr<std::vector<float>> OnsetStrength(std::span<const float> y, double sr,
                                           const OnsetStrengthOptions& options = {});

struct PeakPickOptions {
  int pre_max = 0, post_max = 1, pre_avg = 3, post_avg = 4, wait = 0;
  double delta = 0.07;
};

// librosa 0.7.2 onset_detect's defaults for this sr / hop (see the header comment).
PeakPickOptions OnsetDetectDefaults(double sr, int hop_length);

// Sorted peak indices. InvalidArgument for negative windows/wait, post_max/post_avg < 1.
StatusOr<std::vector<int64_t>> PeakPick(std::span<const float> x, const PeakPickOptions& options);

// onset_detect on a copy of `env` (the input is not modified).
StatusOr<std::vector<int64_t>> OnsetDetect(std::span<const float> env, double sr, int hop_length);

}  // namespace lodge::features

#endif  // LODGE_COMMON_FEATURES_ONSET_H_
