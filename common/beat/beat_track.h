// Dynamic-programming beat tracker equal to librosa 0.7.2 `beat.beat_track(onset_envelope=env,
// sr, hop_length, start_bpm, tightness, trim)` — the "old" tracker used by librosa 0.7.2 ...
// 0.10.1 (spec features-metrics.md §2.8, "Old tracker").
//
// Steps: tempo = EstimateTempo(env, sr, hop, start_bpm) (tempo.h); period P = round-half-even(
// 60 * sr / hop / tempo) frames; local score L = (env / std(env, ddof=1)) convolved ('same') with
// exp(-0.5 * (32 k / P)^2), k = -P..P; DP over predecessors at offsets -2P .. -round(P/2) with the
// penalty -tightness * ln(-d/P)^2 (predecessors before frame 0 allowed at zero score);
// last beat from the median of cumulative-score local maxima; backtracking; trimming of weak
// leading/trailing beats (the end index is exclusive, so the last valid beat is always dropped).
//
// Input: the onset envelope (float32, one value per frame). Output frames index that envelope.
// Where librosa 0.7.2 raises instead of returning (an envelope too short or flat for the
// cumulative score to have a local maximum, or no beat above the trim threshold), this returns
// the tempo and no beats. The std(ddof=1) scale is computed in double and rounded to float32
// (numpy reduces in float32 pairwise: a last-ulp difference that only matters at exact DP ties).
// Hand-written: no maintained library implements librosa's tracker.
// Thread-safety: pure function.
#ifndef LODGE_COMMON_BEAT_BEAT_TRACK_H_
#define LODGE_COMMON_BEAT_BEAT_TRACK_H_

#include <cstdint>
#include <span>
#include <vector>

#include "common/base/status.h"

namespace lodge::beat {

inline constexpr double kDefaultTightness = 100.0;  // librosa beat_track default

struct BeatTrackResult {
  double tempo = 0;                  // BPM (0 when the envelope is all zero, as librosa)
  std::vector<int64_t> beat_frames;  // ascending frame indices
};

// Errors (InvalidArgument): empty or non-finite envelope, sr/hop/start_bpm/tightness not positive.
// An all-zero envelope is not an error: tempo 0 and no beats (librosa 0.7.2).
StatusOr<BeatTrackResult> BeatTrack(std::span<const float> onset_env, double sr, int hop,
                                    double start_bpm, double tightness = kDefaultTightness,
                                    bool trim = true);

// The tracker for a given tempo (librosa's private __beat_tracker), exposed for tests.
StatusOr<std::vector<int64_t>> TrackBeatsAtTempo(std::span<const float> onset_env, double sr,
                                                 int hop, double bpm, double tightness, bool trim);

}  // namespace lodge::beat

#endif  // LODGE_COMMON_BEAT_BEAT_TRACK_H_
