// Beat Alignment Score (Bailando utils/beat_align_score.py, copied by LODGE metric/
// beat_align_score.py; spec features-metrics.md §3.6) and the music beats it is scored against.
//
//   v[t]  = mean_j ||p[t+1, j] - p[t, j]||, t = 0..T-2 (float32, as numpy), over all J joints
//           passed (the references pass 24);
//   v~    = scipy.ndimage.gaussian_filter1d(v, sigma 5): truncate 4 -> radius 20, 41 taps
//           normalised to sum 1, 'reflect' (half-sample symmetric) boundary, float64 inside,
//           float32 out;
//   motion beats M = strict local minima of v~ (first and last index never);
//   BAS = (1/|B|) sum_{b in B} exp(-min_{m in M} (m - b)^2 / 18)  (sigma 3 frames), music ->
//   motion.
// Variants: Bailando truncates the music beats to indices < len(v) = T - 1; LODGE does not (its
// `[:length]` slices librosa.load's (y, sr) tuple instead).
//
// Music beats (frame indices at 30 fps):
//   MusicBeatsLodge(song): LODGE get_music_beat_fromwav: y = load(song, sr=15360); beats =
//     beat_track(onset_strength(y, 15360), sr 15360, hop 512, start_bpm, tightness 100) where
//     start_bpm = tempo(y=y) with librosa's default sr 22050 although y is at 15360 (upstream
//     bug, kept): the onset envelope and tempo of the 15360 Hz samples computed as if at 22050.
//     librosa 0.7.2 (common/features, common/beat).
//   MusicBeatsFromFeatures(F): the one-hot beat column 34 of a (T, 35) feature .npy.
//
// Thread safety: pure functions.
#ifndef LODGE_COMMON_EVAL_BEAT_ALIGN_H_
#define LODGE_COMMON_EVAL_BEAT_ALIGN_H_

#include <cstdint>
#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/eval/joints.h"

namespace lodge::eval {

inline constexpr double kBasSmoothSigma = 5.0;    // calc_db: G(kinetic_vel, 5)
inline constexpr double kGaussianTruncate = 4.0;  // scipy gaussian_filter1d default
inline constexpr double kBasBeatSigma2 = 9.0;     // BA(): exp(-d^2 / 2 / 9)

// The mean joint speed v (T - 1) and its smoothed version. REQUIRES: frames >= 2.
std::vector<float> MeanJointSpeed(const Joints& joints);
std::vector<float> GaussianSmooth(const std::vector<float>& x, double sigma);
// Strict local minima of the smoothed mean joint speed.
std::vector<int64_t> MotionBeats(const Joints& joints);

// BA(music_beats, motion_beats). Errors: no music beat or no motion beat (the reference
// divides by zero / takes the min of an empty array).
StatusOr<double> BeatAlignScore(const std::vector<int64_t>& music_beats,
                                const std::vector<int64_t>& motion_beats);
// Music beats below `length` (Bailando's truncation to len(v)).
std::vector<int64_t> TruncateBeats(const std::vector<int64_t>& beats, int64_t length);

// See the file comment. Errors name the file.
StatusOr<std::vector<int64_t>> MusicBeatsLodge(const std::string& song_path);
StatusOr<std::vector<int64_t>> MusicBeatsFromFeatures(const std::string& features_npy);

}  // namespace lodge::eval

#endif  // LODGE_COMMON_EVAL_BEAT_ALIGN_H_
