// `lodge eval --pred DIR|FILES... --gt DIR|FILES... [--music DIR] [--frames 1024]
//             [--skeleton J.npy | --model M] [--json] [--cache-dir D | --no-cache] [--threads N]`
// `lodge eval --compare A B ... --gt DIR ...`
//
// Scores dance files with the LODGE / Bailando / EDGE metrics (common/eval/evaluate.h): FID_k,
// FID_g, foot-skating ratio, Div_k, Div_g, BAS (with --music) and PFC, as a table like the
// paper's on stdout, or (--json) a JSON document with the per-file values. --compare scores
// several prediction sets (each a folder or a file) against the same ground truth, one row
// each. The ground truth's features are cached in --cache-dir (default
// $XDG_CACHE_HOME/lodge/eval, else ~/.cache/lodge/eval).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "cli/command.h"
#include "cli/flag_conventions.h"
#include "cli/skeleton_flags.h"
#include "common/base/logging.h"
#include "common/bundle/bundle.h"
#include "common/eval/evaluate.h"
#include "common/eval/foot.h"

namespace lodge::cli {
namespace {

struct EvalArgs {
  std::vector<std::string> pred;
  std::vector<std::string> compare;
  std::vector<std::string> gt;
  std::string music;
  int64_t frames = eval::kLodgeFrames;
  SkeletonFlags skeleton;
  bool json = false;
  std::string cache_dir;
  bool no_cache = false;
  int threads = 0;
};

struct ScoredSet {
  std::string label;
  std::vector<eval::SequenceScore> files;
  eval::SetSummary summary;
};

std::string DefaultCacheDir() {
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x != nullptr && *x != '\0')
    return (std::filesystem::path(x) / "lodge" / "eval").string();
  if (const char* h = std::getenv("HOME"); h != nullptr && *h != '\0')
    return (std::filesystem::path(h) / ".cache" / "lodge" / "eval").string();
  return "";
}

nlohmann::json OptionalJson(const std::optional<double>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

// JSON cannot hold NaN/inf (a reference division by zero): null.
nlohmann::json Num(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

nlohmann::json SetJson(const ScoredSet& s) {
  const eval::SetSummary& m = s.summary;
  nlohmann::json j;
  j["set"] = s.label;
  j["count"] = m.count;
  j["summary"] = {{"fid_k", Num(m.fid_k)},
                  {"fid_g", Num(m.fid_g)},
                  {"fid_k_regularised", m.fid_k_regularised},
                  {"fid_g_regularised", m.fid_g_regularised},
                  {"div_k", Num(m.div_k)},
                  {"div_g", Num(m.div_g)},
                  {"bas", OptionalJson(m.bas)},
                  {"bas_bailando_truncated", OptionalJson(m.bas_truncated)},
                  {"pfc", Num(m.pfc)},
                  {"fsr", Num(m.fsr)}};
  nlohmann::json files = nlohmann::json::array();
  for (const eval::SequenceScore& f : s.files)
    files.push_back({{"file", f.path},
                     {"frames", f.frames},
                     {"pfc", Num(f.pfc * eval::kPfcScale)},
                     {"fsr_left", Num(f.fsr_left)},
                     {"fsr_right", Num(f.fsr_right)},
                     {"bas", OptionalJson(f.bas)},
                     {"bas_bailando_truncated", OptionalJson(f.bas_truncated)},
                     {"kinetic", f.kinetic},
                     {"geometric", f.geometric}});
  j["files"] = std::move(files);
  return j;
}

std::string Cell(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, std::abs(v) >= 1e6 ? "%10.3e" : "%10.4f", v);
  return buf;
}
std::string Cell(const std::optional<double>& v) { return v ? Cell(*v) : "         -"; }

void PrintTable(const std::vector<ScoredSet>& sets, const eval::GtFeatures& gt) {
  size_t width = 12;
  for (const ScoredSet& s : sets) width = std::max(width, s.label.size());
  std::printf("%-*s %6s %10s %10s %10s %10s %10s %10s %10s\n", static_cast<int>(width), "set", "N",
              "FID_k", "FID_g", "FSR", "Div_k", "Div_g", "BAS", "PFC");
  const std::optional<double> none;
  std::printf("%-*s %6lld %s %s %s %s %s %s %s\n", static_cast<int>(width), "ground truth",
              static_cast<long long>(gt.kinetic.rows), Cell(none).c_str(), Cell(none).c_str(),
              Cell(none).c_str(), Cell(sets.front().summary.div_k_gt).c_str(),
              Cell(sets.front().summary.div_g_gt).c_str(), Cell(none).c_str(), Cell(none).c_str());
  for (const ScoredSet& s : sets) {
    const eval::SetSummary& m = s.summary;
    std::printf("%-*s %6lld %s %s %s %s %s %s %s%s\n", static_cast<int>(width), s.label.c_str(),
                static_cast<long long>(m.count), Cell(m.fid_k).c_str(), Cell(m.fid_g).c_str(),
                Cell(m.fsr).c_str(), Cell(m.div_k).c_str(), Cell(m.div_g).c_str(),
                Cell(m.bas).c_str(), Cell(m.pfc).c_str(),
                (m.fid_k_regularised || m.fid_g_regularised) ? "  (FID: 1e-5 regularised)" : "");
  }
  std::printf(
      "FID_k, FID_g, FSR, PFC: lower is better; Div_k, Div_g: closer to the ground truth;"
      " BAS: higher (LODGE variant; - without --music)\n");
}

// Rest joints 22/23 (jaw, left eye) of the skeleton the flags name, when it has them (a 55-row
// smplx_neu_J_1.npy or a bundle's skeleton.rest_joints): LODGE's BAS averages 24 joints.
StatusOr<std::optional<eval::FaceRest>> ResolveFace(const SkeletonFlags& f) {
  if (!f.skeleton_path.empty()) {
    auto face = eval::FaceRestFromNpy(f.skeleton_path);
    if (!face.ok()) return face.status().WithContext("--skeleton");
    return face;
  }
  if (!f.model_path.empty()) {
    auto b = bundle::Bundle::Open(f.model_path);
    if (!b.ok()) return b.status().WithContext("--model");
    const std::string name(motion::kRestJointsTensor);
    if ((*b)->Has(name)) {
      LODGE_ASSIGN_OR_RETURN(bundle::ConstTensor t,
                             (*b)->Tensor(name, {motion::kNumSmplxJoints, 3}));
      eval::FaceRest face;
      std::copy(t.data + 22 * 3, t.data + 24 * 3, face.begin());
      return std::optional<eval::FaceRest>(face);
    }
  }
  return std::optional<eval::FaceRest>();
}

Status RunEval(const EvalArgs& args) {
  if (args.pred.empty() == args.compare.empty())
    return InvalidArgumentError("give exactly one of --pred or --compare");
  if (args.frames < 3)
    return InvalidArgumentError("--frames must be >= 3, got " + std::to_string(args.frames));
  if (args.threads < 0) return InvalidArgumentError("--threads must be >= 0");
  if (!args.music.empty() && !std::filesystem::is_directory(args.music))
    return NotFoundError("--music " + args.music + ": no such folder");
  eval::EvalOptions options;
  options.frames = args.frames;
  options.music_dir = args.music;
  options.num_threads = args.threads;
  options.cache_dir =
      args.no_cache ? "" : (args.cache_dir.empty() ? DefaultCacheDir() : args.cache_dir);
  const bool default_skeleton =
      args.skeleton.skeleton_path.empty() && args.skeleton.model_path.empty();
  if (!default_skeleton) {
    LODGE_ASSIGN_OR_RETURN(options.skeleton, ResolveSkeleton(args.skeleton));
  }
  LODGE_ASSIGN_OR_RETURN(options.face, ResolveFace(args.skeleton));

  auto gt_files = eval::ListInputs(args.gt);
  if (!gt_files.ok()) return gt_files.status().WithContext("--gt");
  std::vector<std::pair<std::string, std::vector<std::string>>> inputs;
  if (!args.pred.empty()) {
    auto files = eval::ListInputs(args.pred);
    if (!files.ok()) return files.status().WithContext("--pred");
    inputs.emplace_back(args.pred.size() == 1 ? args.pred.front() : "pred", *files);
  } else {
    for (const std::string& set : args.compare) {
      auto files = eval::ListInputs({set});
      if (!files.ok()) return files.status().WithContext("--compare");
      inputs.emplace_back(set, *files);
    }
  }
  LODGE_ASSIGN_OR_RETURN(eval::GtFeatures gt, eval::GtCache(*gt_files, options));
  std::vector<ScoredSet> sets;
  for (auto& [label, files] : inputs) {
    ScoredSet s;
    s.label = label;
    LODGE_ASSIGN_OR_RETURN(s.files, eval::ScoreFiles(files, options));
    LODGE_ASSIGN_OR_RETURN(s.summary, eval::Summarize(s.files, gt));
    sets.push_back(std::move(s));
  }
  bool any_motion = false;
  for (const ScoredSet& s : sets)
    for (const eval::SequenceScore& f : s.files) any_motion = any_motion || f.from_motion;
  if (default_skeleton && any_motion)
    GetLogger("cli")->warn("no --skeleton or --model: motions went through FK with the {}",
                           options.skeleton.source);
  if (args.json) {
    nlohmann::json j;
    j["format"] = "lodge-eval";
    j["format_version"] = 1;
    j["frames"] = args.frames;
    j["skeleton"] = options.skeleton.source;
    j["ground_truth"] = {{"count", gt.kinetic.rows},
                         {"div_k", Num(sets.front().summary.div_k_gt)},
                         {"div_g", Num(sets.front().summary.div_g_gt)},
                         {"from_cache", gt.from_cache},
                         {"cache_file", gt.cache_path}};
    j["sets"] = nlohmann::json::array();
    for (const ScoredSet& s : sets) j["sets"].push_back(SetJson(s));
    std::printf("%s\n", j.dump(1).c_str());
  } else {
    PrintTable(sets, gt);
  }
  return OkStatus();
}

}  // namespace

void RegisterEvalCommand(CLI::App& app) {
  auto args = std::make_shared<EvalArgs>();
  CLI::App* cmd = app.add_subcommand(
      "eval", "score dances with LODGE's metrics (FID_k, FID_g, FSR, Div_k, Div_g, BAS, PFC)");
  cmd->group(kCommandsLocal);
  cmd->add_option("--pred", args->pred, "predicted motions: a folder of .npy or files")
      ->group(kGroupInput);
  cmd->add_option("--compare", args->compare, "several prediction sets (folders), side by side")
      ->group(kGroupInput);
  cmd->add_option("--gt", args->gt, "ground-truth motions: a folder of .npy or files")
      ->required()
      ->group(kGroupInput);
  cmd->add_option("--music", args->music,
                  "folder of songs (<name>.wav/.flac/.ogg/.mp3) or 35-dim features (<name>.npy)"
                  " for BAS, paired by file name")
      ->group(kGroupInput);
  cmd->add_option("--frames", args->frames, "frames scored by the features (LODGE: 1024)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber)
      ->group(kGroupAnalysis);
  AddSkeletonFlags(cmd, &args->skeleton);
  cmd->add_flag("--json", args->json, "print JSON with per-file values instead of the table")
      ->group(kGroupOutputs);
  cmd->add_option("--cache-dir", args->cache_dir, "where the ground truth's features are cached")
      ->group(kGroupOutputs);
  cmd->add_flag("--no-cache", args->no_cache, "do not read or write the ground-truth cache")
      ->group(kGroupOutputs);
  cmd->add_option("--threads", args->threads, "threads (0 = all cores)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber)
      ->group(kGroupAnalysis);
  cmd->callback([args] {
    const Status s = RunEval(*args);
    if (!s.ok()) Fail("eval", s);
  });
}

}  // namespace lodge::cli
