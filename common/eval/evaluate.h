// Scoring sets of dance files the way LODGE's paper table does (`lodge eval`): per file the
// LODGE features (kinetic 66-d, geometric 32-d of LodgePrep joints), EDGE's PFC score, LODGE's
// foot-skating ratio and, with music, BAS; per set FID_k, FID_g (normalised with the ground
// truth's statistics), Div_k, Div_g, mean BAS (LODGE variant, untruncated; the Bailando
// truncated one beside), PFC (x 10000) and FSR ((mean left + mean right) / 2).
//
// Input files (.npy, float32 or float64):
//   (T, 139) LODGE motions (also (1, T, 139)), (T, 319) (first 139 columns, LODGE's
//   mofea319) and (T, 135) / (T, 315) (no contacts: 4 zero columns prepended, as upstream):
//   FK with the given skeleton -> (T, 22, 3);
//   (T, J, 3) joints, J >= 22, SMPL order, y up, metres.
// Every file of a run (predictions and ground truth) must have the same joint count.
// Features use the first `frames` frames (a shorter motion is an error naming the file); BAS,
// PFC and FSR use the whole motion. BAS's motion beats come from the joints with the first
// frame's root removed (LODGE calc_db) and average the speed of 24 SMPL-X joints for motions
// (the 22 of the body plus jaw and left eye, EvalOptions::face) as LODGE does; without face
// rest joints (the default skeleton, a 22-row file) a motion's BAS averages the 22 body joints.
// Joint inputs use all J they have.
// Music for BAS: <music_dir>/<stem>.{wav,flac,ogg,mp3} (LODGE's beats from the song,
// MusicBeatsLodge) or <music_dir>/<stem>.npy (a 35-dim feature file, its beat column); a
// missing song is an error naming the motion and the folder.
//
// The ground truth's features are cached (`GtCache`): the file is
// <cache_dir>/eval-gt-<key>.npy, (N, 99) float32 = [kinetic 66 | geometric 32 | joint count]
// per GT file in name order, where key = SHA-256 of the cache format version, `frames`, the
// skeleton's rest joints and, per GT file, its absolute path, size and modification time. A
// changed, added or removed GT file, or other options, give another key (the dataset is scanned
// again).
//
// Threads: files are scored in parallel (num_threads, 0 = all cores); results do not depend
// on it. Thread safety: functions are reentrant.
#ifndef LODGE_COMMON_EVAL_EVALUATE_H_
#define LODGE_COMMON_EVAL_EVALUATE_H_

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/eval/fid.h"
#include "common/eval/joints.h"
#include "common/motion/skeleton.h"

namespace lodge::eval {

inline constexpr int kLodgeKineticDims = 3 * kLodgeJoints;  // 66
inline constexpr int kCacheFormatVersion = 1;
// Refuse inputs larger than this many frames (4 hours at 30 fps): a guard, not a format limit.
inline constexpr int64_t kMaxFrames = int64_t{4} * 3600 * 30;

struct EvalOptions {
  int64_t frames = kLodgeFrames;
  motion::Skeleton skeleton = motion::DefaultSkeleton();
  // Rest joints 22/23 (jaw, left eye) when the skeleton came with them (a 55-row file): BAS of
  // motions then averages 24 joints like LODGE's.
  std::optional<FaceRest> face;
  std::string music_dir;  // empty: no BAS
  std::string cache_dir;  // empty: no GT cache
  int num_threads = 0;    // 0: hardware concurrency
};

// A file's joints and what it was: `joints_in_file` is J for (T, J, 3) inputs, 22 for motions.
struct LoadedJoints {
  Joints joints;
  int joints_in_file = 0;
  bool from_motion = false;
};
StatusOr<LoadedJoints> LoadJointsFile(const std::string& path, const motion::Skeleton& skeleton,
                                      const std::optional<FaceRest>& face = std::nullopt);

// Arguments -> .npy files: a folder gives its *.npy files (sorted by name, not recursive), a
// file is taken as is. Errors: a missing path, a folder without .npy files (naming it),
// nothing at all.
StatusOr<std::vector<std::string>> ListInputs(const std::vector<std::string>& args);

struct SequenceScore {
  std::string path;
  std::string name;  // file stem
  int64_t frames = 0;
  int joints = 0;
  bool from_motion = false;      // a (T, 139) motion (FK), not joints
  std::vector<float> kinetic;    // 66
  std::vector<float> geometric;  // 32
  double pfc = 0;                // EDGE per-sequence score (x 10000 is the reported PFC)
  double fsr_left = 0, fsr_right = 0;
  std::optional<double> bas;            // LODGE (untruncated music beats)
  std::optional<double> bas_truncated;  // Bailando (beats < T - 1)
};

// Scores one loaded sequence (`path` names it in errors and results).
StatusOr<SequenceScore> ScoreJoints(const LoadedJoints& loaded, const std::string& path,
                                    const EvalOptions& options, bool features_only = false);

// Scores files (in parallel). Features only when `features_only` (the ground truth).
StatusOr<std::vector<SequenceScore>> ScoreFiles(const std::vector<std::string>& paths,
                                                const EvalOptions& options,
                                                bool features_only = false);

struct GtFeatures {
  FeatureMatrix kinetic;    // (N, 66)
  FeatureMatrix geometric;  // (N, 32)
  int joints = 0;           // joint count of the GT files
  bool from_cache = false;
  std::string cache_path;  // empty without a cache
};
// The GT features, from the cache when its key matches, else computed (and written there).
StatusOr<GtFeatures> GtCache(const std::vector<std::string>& gt_paths, const EvalOptions& options);

struct SetSummary {
  int64_t count = 0;
  double fid_k = 0, fid_g = 0;
  bool fid_k_regularised = false, fid_g_regularised = false;
  double div_k = 0, div_g = 0;
  double div_k_gt = 0, div_g_gt = 0;
  std::optional<double> bas, bas_truncated;  // set when every file has a BAS
  double pfc = 0;                            // 10000 x mean score
  double fsr = 0;
};
// Errors: joint counts of prediction and GT differ; FID errors (too few files).
StatusOr<SetSummary> Summarize(const std::vector<SequenceScore>& pred, const GtFeatures& gt);

}  // namespace lodge::eval

#endif  // LODGE_COMMON_EVAL_EVALUATE_H_
