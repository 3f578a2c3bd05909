#include "common/eval/evaluate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <functional>
#include <map>

#include "common/base/file_util.h"
#include "common/base/logging.h"
#include "common/base/npy.h"
#include "common/base/parallel_for.h"
#include "common/base/sha256.h"
#include "common/eval/beat_align.h"
#include "common/eval/foot.h"
#include "common/eval/geometric.h"
#include "common/eval/kinetic.h"

namespace lodge::eval {
namespace {

namespace fs = std::filesystem;

// Largest input file read (bytes): 4 hours of (T, 319) float64 is 2.6 GB; refuse above.
constexpr uintmax_t kMaxFileBytes = uintmax_t{3} << 30;
constexpr const char* kSongExtensions[] = {".wav", ".flac", ".ogg", ".mp3"};

std::string Stem(const std::string& path) { return fs::path(path).stem().string(); }

StatusOr<std::vector<int64_t>> MusicBeatsFor(const std::string& motion_path,
                                             const std::string& music_dir) {
  const std::string stem = Stem(motion_path);
  for (const char* ext : kSongExtensions) {
    const fs::path song = fs::path(music_dir) / (stem + ext);
    if (fs::is_regular_file(song)) return MusicBeatsLodge(song.string());
  }
  const fs::path feat = fs::path(music_dir) / (stem + ".npy");
  if (fs::is_regular_file(feat)) return MusicBeatsFromFeatures(feat.string());
  return NotFoundError(motion_path + ": no song for BAS: none of " + stem +
                       ".{wav,flac,ogg,mp3,npy} in " + music_dir);
}

StatusOr<SequenceScore> ScoreOne(const std::string& path, const EvalOptions& options,
                                 bool features_only) {
  LODGE_ASSIGN_OR_RETURN(LoadedJoints loaded, LoadJointsFile(path, options.skeleton, options.face));
  return ScoreJoints(loaded, path, options, features_only);
}

FeatureMatrix Stack(const std::vector<SequenceScore>& scores, bool kinetic) {
  FeatureMatrix m;
  m.rows = static_cast<int64_t>(scores.size());
  m.cols = kinetic ? kLodgeKineticDims : kGeometricDims;
  for (const SequenceScore& s : scores) {
    const std::vector<float>& v = kinetic ? s.kinetic : s.geometric;
    m.data.insert(m.data.end(), v.begin(), v.end());
  }
  return m;
}

StatusOr<std::string> CacheKey(const std::vector<std::string>& paths, const EvalOptions& o) {
  std::string text = "lodge-eval-gt v";
  text += std::to_string(kCacheFormatVersion);
  text += "\nframes ";
  text += std::to_string(o.frames);
  text += "\nskeleton";
  for (float v : o.skeleton.rest) {
    char buf[32];
    std::snprintf(buf, sizeof buf, " %a", static_cast<double>(v));  // exact
    text += buf;
  }
  text += "\n";
  for (const std::string& p : paths) {
    std::error_code ec;
    const fs::path abs = fs::absolute(p, ec);
    const uintmax_t size = fs::file_size(p, ec);
    if (ec) return NotFoundError(p + ": " + ec.message());
    const auto mtime = fs::last_write_time(p, ec).time_since_epoch().count();
    if (ec) return NotFoundError(p + ": " + ec.message());
    text += abs.string() + "\t" + std::to_string(size) + "\t" + std::to_string(mtime) + "\n";
  }
  return Sha256Hex(text.data(), text.size());
}

}  // namespace

StatusOr<LoadedJoints> LoadJointsFile(const std::string& path, const motion::Skeleton& skeleton,
                                      const std::optional<FaceRest>& face) {
  std::error_code ec;
  const uintmax_t bytes = fs::file_size(path, ec);
  if (ec) return NotFoundError(path + ": " + ec.message());
  if (bytes > kMaxFileBytes)
    return InvalidArgumentError(path + ": file too large (" + std::to_string(bytes) + " bytes)");
  LODGE_ASSIGN_OR_RETURN(NpyArray a, ReadNpy(path));
  std::vector<int64_t> shape = a.shape;
  if (shape.size() == 3 && shape[0] == 1 && shape[2] != 3) shape.erase(shape.begin());
  LoadedJoints out;
  if (shape.size() == 2) {
    const int64_t T = shape[0], D = shape[1];
    if (D != 139 && D != 319 && D != 135 && D != 315)
      return InvalidArgumentError(path +
                                  ": expected a motion (T, 139) (or 319/135/315 columns) "
                                  "or joints (T, J, 3), got " +
                                  a.ShapeString());
    if (T < 1 || T > kMaxFrames)
      return InvalidArgumentError(path + ": frame count out of range, got " + a.ShapeString());
    const std::vector<float> v = a.ToFloat();
    const int64_t lead = (D == 135 || D == 315) ? motion::kContactDims : 0;
    const int64_t used = motion::kMotionDims - lead;
    std::vector<float> m(T * motion::kMotionDims, 0.0f);
    for (int64_t t = 0; t < T; ++t)
      std::copy_n(v.data() + t * D, used, m.data() + t * motion::kMotionDims + lead);
    LODGE_ASSIGN_OR_RETURN(motion::Motion motion, motion::MotionFromArray(m.data(), T, path));
    out.joints = JointsFromMotion(skeleton, motion, face);
    out.joints_in_file = motion::kNumBodyJoints;
    out.from_motion = true;
    return out;
  }
  if (shape.size() == 3 && shape[2] == 3) {
    if (shape[1] < kLodgeJoints)
      return InvalidArgumentError(path + ": joints (T, J, 3) need J >= 22 (SMPL order), got " +
                                  a.ShapeString());
    if (shape[0] < 1 || shape[0] > kMaxFrames)
      return InvalidArgumentError(path + ": frame count out of range, got " + a.ShapeString());
    out.joints.frames = shape[0];
    out.joints.joints = static_cast<int>(shape[1]);
    out.joints.xyz = a.ToFloat();
    out.joints_in_file = out.joints.joints;
    LODGE_RETURN_IF_ERROR(ValidateJoints(out.joints, path));
    return out;
  }
  return InvalidArgumentError(path + ": expected a motion (T, 139) or joints (T, J, 3), got " +
                              a.ShapeString());
}

StatusOr<std::vector<std::string>> ListInputs(const std::vector<std::string>& args) {
  std::vector<std::string> files;
  for (const std::string& arg : args) {
    std::error_code ec;
    if (fs::is_directory(arg, ec)) {
      std::vector<std::string> here;
      for (const auto& e : fs::directory_iterator(arg, ec))
        if (e.is_regular_file() && e.path().extension() == ".npy")
          here.push_back(e.path().string());
      if (ec) return NotFoundError(arg + ": " + ec.message());
      if (here.empty()) return InvalidArgumentError(arg + ": folder has no .npy files");
      std::sort(here.begin(), here.end());
      files.insert(files.end(), here.begin(), here.end());
    } else if (fs::is_regular_file(arg, ec)) {
      files.push_back(arg);
    } else {
      return NotFoundError(arg + ": no such file or folder");
    }
  }
  if (files.empty()) return InvalidArgumentError("no input files");
  return files;
}

StatusOr<SequenceScore> ScoreJoints(const LoadedJoints& loaded, const std::string& path,
                                    const EvalOptions& options, bool features_only) {
  const Joints& j = loaded.joints;
  if (j.frames < options.frames)
    return InvalidArgumentError(path + ": motion has " + std::to_string(j.frames) +
                                " frames, shorter than --frames " + std::to_string(options.frames));
  SequenceScore s;
  s.path = path;
  s.name = Stem(path);
  s.frames = j.frames;
  s.joints = loaded.joints_in_file;
  s.from_motion = loaded.from_motion;
  const Joints prep = LodgePrep(j, options.frames);
  s.kinetic = KineticFeatures(prep);
  s.geometric = GeometricFeatures(prep);
  if (features_only) return s;
  s.pfc = PfcScore(YUpToZUp(j));
  const FootSkatingResult fsr = FootSkating(j);
  s.fsr_left = fsr.left;
  s.fsr_right = fsr.right;
  if (!options.music_dir.empty()) {
    LODGE_ASSIGN_OR_RETURN(std::vector<int64_t> music, MusicBeatsFor(path, options.music_dir));
    const std::vector<int64_t> dance = MotionBeats(BailandoPrep(j));
    auto full = BeatAlignScore(music, dance);
    if (!full.ok()) return full.status().WithContext(path);
    auto trunc = BeatAlignScore(TruncateBeats(music, j.frames - 1), dance);
    s.bas = *full;
    if (trunc.ok()) s.bas_truncated = *trunc;
  }
  return s;
}

StatusOr<std::vector<SequenceScore>> ScoreFiles(const std::vector<std::string>& paths,
                                                const EvalOptions& options, bool features_only) {
  if (options.frames < 3) return InvalidArgumentError("--frames must be >= 3");
  std::vector<SequenceScore> scores(paths.size());
  LODGE_RETURN_IF_ERROR(ParallelFor(static_cast<int>(paths.size()), options.num_threads,
                                    [&](int i, int /*worker*/) -> Status {
                                      auto s = ScoreOne(paths[i], options, features_only);
                                      if (!s.ok()) return s.status();
                                      scores[i] = std::move(*s);
                                      return OkStatus();
                                    }));
  for (const SequenceScore& s : scores)
    if (s.joints != scores.front().joints)
      return InvalidArgumentError("joint counts differ: " + scores.front().path + " has " +
                                  std::to_string(scores.front().joints) + " joints, " + s.path +
                                  " has " + std::to_string(s.joints));
  return scores;
}

StatusOr<GtFeatures> GtCache(const std::vector<std::string>& gt_paths, const EvalOptions& options) {
  GtFeatures gt;
  constexpr int64_t kCols = kLodgeKineticDims + kGeometricDims;
  auto split = [&](const std::vector<float>& rows, int64_t n) {
    gt.kinetic = {n, kLodgeKineticDims, {}};
    gt.geometric = {n, kGeometricDims, {}};
    for (int64_t i = 0; i < n; ++i) {
      const float* r = rows.data() + i * (kCols + 1);
      gt.kinetic.data.insert(gt.kinetic.data.end(), r, r + kLodgeKineticDims);
      gt.geometric.data.insert(gt.geometric.data.end(), r + kLodgeKineticDims, r + kCols);
    }
  };
  if (!options.cache_dir.empty()) {
    LODGE_ASSIGN_OR_RETURN(std::string key, CacheKey(gt_paths, options));
    gt.cache_path =
        (fs::path(options.cache_dir) / ("eval-gt-" + key.substr(0, 32) + ".npy")).string();
    if (fs::is_regular_file(gt.cache_path)) {
      auto cached = ReadNpy(gt.cache_path);
      const int64_t n = static_cast<int64_t>(gt_paths.size());
      if (cached.ok() && cached->dtype == NpyDtype::kFloat32 && cached->shape.size() == 2 &&
          cached->shape[0] == n && cached->shape[1] == kCols + 1) {
        const std::vector<float> rows = cached->ToFloat();
        split(rows, n);
        gt.joints = static_cast<int>(rows[kCols]);
        gt.from_cache = true;
        return gt;
      }
      GetLogger("eval")->warn("ignoring unreadable GT cache {}", gt.cache_path);
    }
  }
  LODGE_ASSIGN_OR_RETURN(std::vector<SequenceScore> scores,
                         ScoreFiles(gt_paths, options, /*features_only=*/true));
  const int64_t n = static_cast<int64_t>(scores.size());
  std::vector<float> rows;
  rows.reserve(n * (kCols + 1));
  for (const SequenceScore& s : scores) {
    rows.insert(rows.end(), s.kinetic.begin(), s.kinetic.end());
    rows.insert(rows.end(), s.geometric.begin(), s.geometric.end());
    rows.push_back(static_cast<float>(s.joints));
  }
  split(rows, n);
  gt.joints = scores.front().joints;
  if (!gt.cache_path.empty()) {
    Status made = MakeDirectories(options.cache_dir);
    if (made.ok()) made = WriteNpy(gt.cache_path, MakeNpyFloat32({n, kCols + 1}, rows.data()));
    if (!made.ok()) GetLogger("eval")->warn("could not write the GT cache: {}", made.ToString());
  }
  return gt;
}

StatusOr<SetSummary> Summarize(const std::vector<SequenceScore>& pred, const GtFeatures& gt) {
  if (pred.empty()) return InvalidArgumentError("no predicted files");
  if (pred.front().joints != gt.joints)
    return InvalidArgumentError("joint counts differ: " + pred.front().path + " has " +
                                std::to_string(pred.front().joints) +
                                " joints, the ground truth files have " +
                                std::to_string(gt.joints));
  SetSummary s;
  s.count = static_cast<int64_t>(pred.size());
  for (bool kinetic : {true, false}) {
    const FeatureMatrix& g = kinetic ? gt.kinetic : gt.geometric;
    const NormStats stats = ComputeNormStats(g);
    const FeatureMatrix g_n = ApplyNorm(g, stats);
    const FeatureMatrix p_n = ApplyNorm(Stack(pred, kinetic), stats);
    LODGE_ASSIGN_OR_RETURN(FidResult fid, Fid(p_n, g_n));
    (kinetic ? s.fid_k : s.fid_g) = fid.fid;
    (kinetic ? s.fid_k_regularised : s.fid_g_regularised) = fid.regularised;
    (kinetic ? s.div_k : s.div_g) = Diversity(p_n);
    (kinetic ? s.div_k_gt : s.div_g_gt) = Diversity(g_n);
  }
  double pfc = 0, left = 0, right = 0, bas = 0, bas_t = 0;
  bool all_bas = true, all_bas_t = true;
  for (const SequenceScore& p : pred) {
    pfc += p.pfc;
    left += p.fsr_left;
    right += p.fsr_right;
    all_bas = all_bas && p.bas.has_value();
    all_bas_t = all_bas_t && p.bas_truncated.has_value();
    if (p.bas) bas += *p.bas;
    if (p.bas_truncated) bas_t += *p.bas_truncated;
  }
  const double n = static_cast<double>(pred.size());
  s.pfc = pfc / n * kPfcScale;
  s.fsr = (left / n + right / n) / 2;
  if (all_bas) s.bas = bas / n;
  if (all_bas_t) s.bas_truncated = bas_t / n;
  return s;
}

}  // namespace lodge::eval
