// `lodge generate`: a song (or its features) -> a long dance, in one process.
//
//   lodge generate <song | --features F.npy> -m M.safetensors [sampling flags: sampling_flags.h]
//       [--threads N] [--name NAME] [--export bvh,smplx-npz,joints] [--up y|z]
//       [--video [--gif] [--width W --height H]] [--skeleton J.npy] -o OUTDIR
//
// Writes OUTDIR/<name>.npy, (T, 139) float32 in the official layout (improved: T = song frames;
// official: floor(T/256)*256), OUTDIR/<name>.json (model hash, seed, options, plan, timings,
// an untrained warning for random bundles), the chosen exports and, with --video, <name>.mp4
// with the song (common/motion/job_outputs.h). Progress: a bar on a terminal (stage, windows,
// sampler steps, ETA), plain log lines otherwise.
//
// The song runs through the cluster code in this process (issue #4 "single machine"):
// local_cluster::RunInProcess = a Coordinator with the PipelineBackend (global stage, stitching)
// and N in-process Workers with the PipelineExecutor (one local window each at a time) over
// inproc://; --threads cores (0: all) are split between N = min(cores, local windows) workers and
// cores / N intra-op threads per window (pipeline::SplitThreads). The job store is SQLite ":memory:"; the coordinator's
// own copy of the output goes to a temp dir OUTDIR/.lodge-generate-XXXXXX that is removed
// afterwards, so nothing but the files above is left. Flags map onto GenerateOptions /
// JobSpec (defaults live in common/pipeline/generate.h and diffusion/sampler_options.h).
#include <stdlib.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "cli/command.h"
#include "cli/flag_conventions.h"
#include "cli/sampling_flags.h"
#include "cli/skeleton_flags.h"
#include "common/base/file_util.h"
#include "common/base/logging.h"
#include "common/base/npy.h"
#include "common/features/music_features.h"
#include "common/motion/job_outputs.h"
#include "common/pipeline/generate.h"
#include "common/pipeline/numerics.h"
#include "common/pipeline/genre.h"
#include "common/pipeline/step_progress.h"
#include "common/pipeline/thread_pool.h"
#include "common/pipeline_wire/keyframe_convert.h"
#include "common/pipeline_wire/segment_convert.h"
#include "coordinator/pipeline_backend.h"
#include "local_cluster/local_cluster.h"
#include "worker/pipeline_executor.h"

namespace lodge::cli {
namespace {

struct GenerateFlags {
  std::string song;
  std::string features;
  std::string model;
  std::string output_dir;
  std::string name;
  SamplingFlags sampling;
  int threads = pipeline::GenerateOptions().threads;
  std::string precision = "fp32";  // nn::ops::Precision of the networks' GEMMs
  std::vector<std::string> exports;  // bvh | smplx-npz | joints
  std::string up = motion::UpAxisName(motion::ExportOptions().up);
  bool video = false;
  bool gif = false;
  int video_width = motion::SceneOptions().width;
  int video_height = motion::SceneOptions().height;
  std::string skeleton;  // rest joints .npy for exports/video (default: the bundle's)
};

// Features from --features (T, 35) .npy (float32 or float64) or from the song.
Status LoadFeatures(const GenerateFlags& f, std::vector<float>* out, int64_t* frames, int* dims) {
  if (!f.features.empty()) {
    LODGE_ASSIGN_OR_RETURN(NpyArray a, ReadNpy(f.features));
    if (a.shape.size() != 2)
      return InvalidArgumentError("--features " + f.features + ": expected a (T, 35) array, got " + a.ShapeString());
    if (a.dtype != NpyDtype::kFloat32 && a.dtype != NpyDtype::kFloat64)
      return InvalidArgumentError("--features " + f.features + ": expected float32 or float64");
    *out = a.ToFloat();
    *frames = a.shape[0];
    *dims = static_cast<int>(a.shape[1]);
    return OkStatus();
  }
  LODGE_ASSIGN_OR_RETURN(features::MusicFeatures mf, features::ComputeMusicFeatures(f.song));
  const MatrixRM feat = mf.ToFloat32();
  out->assign(feat.data(), feat.data() + feat.size());
  *frames = feat.rows();
  *dims = static_cast<int>(feat.cols());
  return OkStatus();
}

// Renders the job's progress: on a terminal a one-line bar refreshed about once a second (stage,
// windows, sampler steps from the StepProgress counters, ETA from the step rate); otherwise a
// log line per state change or finished window. Stage "global" while the job is QUEUED (the
// global stage runs on the coordinator's background pool), "local" while its windows are
// sampled. Also times the two stages for the sidecar.
class ProgressReporter {
 public:
  // global_total: global windows x global steps; the local total is the job's windows x
  // local_steps_per_window.
  ProgressReporter(const pipeline::StepProgress* steps, int64_t global_total, int local_steps_per_window)
      : tty_(::isatty(STDERR_FILENO) == 1),
        steps_(steps),
        global_total_(std::max<int64_t>(1, global_total)),
        local_steps_per_window_(local_steps_per_window),
        start_(std::chrono::steady_clock::now()) {}
  void operator()(const v1::JobInfo& info) {
    const auto now = std::chrono::steady_clock::now();
    const bool local = info.state() != v1::JOB_QUEUED;
    if (local && !local_started_) {
      local_started_ = true;
      local_start_ = now;
      global_seconds_ = std::chrono::duration<double>(now - start_).count();
    }
    if (info.state() == v1::JOB_SUCCEEDED) local_seconds_ = std::chrono::duration<double>(now - local_start_).count();
    const char* stage = local ? "local" : "global";
    const bool new_stage = stage_ != stage;
    if (new_stage) {
      stage_ = stage;
      if (tty_ && !first_) std::fputc('\n', stderr);
      first_ = false;
    }
    const int64_t total =
        local ? std::max<int64_t>(1, static_cast<int64_t>(info.windows_total()) * local_steps_per_window_) : global_total_;
    const int64_t done = std::min(total, (local ? steps_->local_steps : steps_->global_steps).load());
    const double elapsed = std::chrono::duration<double>(now - (local ? local_start_ : start_)).count();
    const double frac = static_cast<double>(done) / static_cast<double>(total);
    const double eta = frac > 0 ? elapsed * (1 - frac) / frac : -1;
    const int windows_done = std::max(0, info.windows_done());
    if (tty_) {
      constexpr int kWidth = 30;
      const int filled = static_cast<int>(frac * kWidth);
      std::string line = std::string("\r") + (local ? "local " : "global") + " [" +
                         std::string(static_cast<size_t>(filled), '#') +
                         std::string(static_cast<size_t>(kWidth - filled), '.') + "]";
      if (local) line += " windows " + std::to_string(windows_done) + "/" + std::to_string(info.windows_total());
      line += " steps " + std::to_string(done) + "/" + std::to_string(total);
      char tail[32];
      if (eta >= 0) std::snprintf(tail, sizeof tail, "  ETA %4.0fs ", eta);
      else std::snprintf(tail, sizeof tail, "  ETA    ?s ");
      std::fputs((line + tail).c_str(), stderr);
      std::fflush(stderr);
    } else if (new_stage || windows_done != logged_windows_) {
      logged_windows_ = windows_done;
      if (!local) GetLogger("cli")->info("global stage (key motions of the whole song)...");
      else GetLogger("cli")->info("local: windows {}/{}, steps {}/{}, ETA {:.0f} s", windows_done,
                                  info.windows_total(), done, total, std::max(0.0, eta));
    }
  }
  void Finish() {
    if (tty_ && !first_) std::fputc('\n', stderr);
  }
  double global_seconds() const { return global_seconds_; }
  double local_seconds() const { return local_seconds_; }

 private:
  bool tty_;
  const pipeline::StepProgress* steps_;
  int64_t global_total_;
  int local_steps_per_window_;
  bool first_ = true;
  bool local_started_ = false;
  int logged_windows_ = -1;
  std::string stage_;
  std::chrono::steady_clock::time_point start_, local_start_;
  double global_seconds_ = 0, local_seconds_ = 0;
};

// A temp directory OUTDIR/.lodge-generate-XXXXXX for the in-process coordinator's copy of the
// output, removed (with everything in it) when this goes out of scope.
class ScratchDir {
 public:
  static StatusOr<std::unique_ptr<ScratchDir>> Create(const std::string& parent) {
    std::string templ = (std::filesystem::path(parent) / ".lodge-generate-XXXXXX").string();
    if (::mkdtemp(templ.data()) == nullptr) {
      return ErrnoToStatus(errno, "-o " + parent + ": cannot create a temp directory");
    }
    return std::unique_ptr<ScratchDir>(new ScratchDir(templ));
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::string& path() const { return path_; }

 private:
  explicit ScratchDir(std::string path) : path_(std::move(path)) {}
  std::string path_;
};

Status RunGenerate(const GenerateFlags& f) {
  if (f.song.empty() == f.features.empty())
    return InvalidArgumentError("give exactly one of a song file or --features F.npy");
  if (f.model.empty()) return InvalidArgumentError("--model is required (a bundle from `lodge convert`)");
  if (f.output_dir.empty()) return InvalidArgumentError("-o/--output is required (an output directory)");
  if (f.threads < 0) return InvalidArgumentError("--threads must be >= 0 (0: all cores)");
  motion::JobOutputOptions out;
  LODGE_ASSIGN_OR_RETURN(out.formats, ParseExportList(f.exports));
  if (f.gif && !f.video) return InvalidArgumentError("--gif needs --video");
  if (f.name.find('/') != std::string::npos)
    return InvalidArgumentError("--name " + f.name + ": must be a file name without '/'");

  LODGE_ASSIGN_OR_RETURN(out.exports.up, motion::ParseUpAxis(f.up));
  pipeline::GenerateOptions o;
  LODGE_RETURN_IF_ERROR(ResolveSampling(f.sampling, &o));
  o.threads = f.threads;

  std::vector<float> feats;
  int64_t frames = 0;
  int dims = 0;
  LODGE_RETURN_IF_ERROR(LoadFeatures(f, &feats, &frames, &dims));

  auto log = GetLogger("cli");
  const auto t_load = std::chrono::steady_clock::now();
  const StatusOr<nn::ops::Precision> precision = nn::ops::ParsePrecision(f.precision);
  if (!precision.ok()) return precision.status().WithContext("--precision");
  LODGE_ASSIGN_OR_RETURN(std::shared_ptr<const pipeline::LodgeModel> model,
                         pipeline::LodgeModel::Load(f.model, *precision));
  const double load_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_load).count();
  // (An untrained bundle is announced once, by Bundle::Open.)
  o.genre = 0;
  if (!f.sampling.genre.empty()) {
    LODGE_ASSIGN_OR_RETURN(
        o.genre,
        pipeline::ParseGenre(f.sampling.genre, model->config().local.num_genres, "--genre"));
  }
  LODGE_RETURN_IF_ERROR(pipeline::ValidateFeatures(feats.data(), frames, dims, model->config().global.cond_dim)
                            .WithContext(f.features.empty() ? f.song : "--features " + f.features));
  if (!f.sampling.keyframes.empty()) {
    LODGE_ASSIGN_OR_RETURN(
        o.keyframes, pipeline::LoadKeyframes(f.sampling.keyframes, model->config().pipeline.fps));
  }
  // Checked here (before the global stage) with the messages `pipeline::Generate` gives.
  LODGE_ASSIGN_OR_RETURN(const pipeline::SongPlan plan, pipeline::PlanSong(frames, model->config().pipeline, o.mode));
  LODGE_RETURN_IF_ERROR(pipeline::ValidateKeyframes(plan, o.keyframes));

  const std::string source = f.features.empty() ? f.song : f.features;
  const std::string name = f.name.empty() ? std::filesystem::path(source).stem().string() : f.name;
  v1::JobSpec spec;
  spec.set_song(name);
  const std::vector<uint8_t> feat_npy = SerializeNpy(MakeNpyFloat32({frames, dims}, feats.data()));
  spec.set_features_npy(std::string(feat_npy.begin(), feat_npy.end()));
  spec.set_genre(o.genre);
  spec.set_seed(o.seed);
  spec.set_noise(static_cast<v1::NoiseGenerator>(static_cast<int>(o.generator)));
  spec.set_compat(pipeline::CompatModeName(o.mode));
  transport::SamplerOptionsToProto(o.local_sampler, spec.mutable_sampler());
  spec.set_global_steps(o.global_sampler.steps);
  for (const pipeline::Keyframe& k : o.keyframes) transport::KeyframeToProto(k, spec.add_keyframes());

  // The in-process cluster's info lines (workers connecting, job submitted, ...) are internals
  // of `lodge generate`: only its warnings and errors show, unless --log-level asks for debug.
  for (const char* logger_name : {"coordinator", "worker"}) {
    auto l = GetLogger(logger_name);
    if (l->level() == spdlog::level::info) l->set_level(spdlog::level::warn);
  }
  const int slots = pipeline::ResolveThreads(o.threads);
  pipeline::StepProgress steps;
  coordinator::PipelineBackend backend(model, slots, &steps);
  worker::PipelineExecutor executor(model, &steps);
  LODGE_RETURN_IF_ERROR(MakeDirectories(f.output_dir));
  LODGE_ASSIGN_OR_RETURN(std::unique_ptr<ScratchDir> scratch, ScratchDir::Create(f.output_dir));
  local_cluster::LocalClusterOptions lopt;
  // The cores are split between local windows side by side and each window's intra-op threads
  // (the global stage does the same with its windows in the backend).
  const pipeline::ThreadSplit split = pipeline::SplitThreads(slots, plan.local_num);
  lopt.workers = split.windows;
  lopt.capacity = 1;
  lopt.threads = split.per_window;
  lopt.output_dir = scratch->path();
  // In-process workers cannot be lost silently (heartbeats still run); a full-size DDPM window
  // (1000 steps) on a slow machine must not hit the cluster's 30-minute per-segment deadline.
  lopt.segment_deadline = std::chrono::hours(24);
  const int local_steps = o.local_sampler.kind == diffusion::SamplerKind::kDdim ? o.local_sampler.steps
                                                                                 : model->local_schedule().num_timesteps;
  ProgressReporter progress(&steps, static_cast<int64_t>(plan.global_num) * o.global_sampler.steps, local_steps);
  lopt.on_progress = [&progress](const v1::JobInfo& info) { progress(info); };
  lopt.progress_interval = std::chrono::milliseconds(1000);
  auto bytes = local_cluster::RunInProcess(backend, executor, spec, lopt);
  progress.Finish();
  scratch.reset();
  if (!bytes.ok()) return bytes.status();
  LODGE_ASSIGN_OR_RETURN(NpyArray stitched, ParseNpy(bytes->data(), bytes->size(), "stitched motion of " + name));
  if (stitched.shape != std::vector<int64_t>{plan.output_frames, 139} || stitched.dtype != NpyDtype::kFloat32) {
    return InternalError("stitched motion of " + name + " is " + stitched.ShapeString() + ", expected (" +
                         std::to_string(plan.output_frames) + ", 139) float32");
  }
  motion::Motion result;
  result.frames = plan.output_frames;
  result.data = stitched.ToFloat();

  nlohmann::json j;
  j["format"] = "lodge-motion";
  j["format_version"] = 1;
  j["lodge_version"] = LODGE_VERSION;
  j["motion_file"] = name + ".npy";
  j["shape"] = {plan.output_frames, 139};
  j["layout"] = "contact 4 | root x,y,z 3 | 22 joints x 6D 132 (official LODGE layout, unnormalized)";
  j["fps"] = model->config().pipeline.fps;
  j["source"] = source;
  j["model"] = {{"path", f.model}, {"hash", model->bundle().model_hash()}, {"untrained", model->bundle().untrained()}};
  if (model->bundle().untrained()) j["warning"] = "random, untrained bundle: the output is not a dance";
  j["seed"] = o.seed;
  // What decides the output's last bits here (common/pipeline/numerics.h).
  const pipeline::Numerics numerics = pipeline::LocalNumerics(model->precision());
  j["numerics"] = {{"canonical", numerics.ToString()}, {"fingerprint", numerics.Fingerprint()}};
  j["options"] = {
      {"compat", pipeline::CompatModeName(o.mode)},
      {"noise", random::NoiseGeneratorName(o.generator)},
      {"sampler", diffusion::SamplerKindName(o.local_sampler.kind)},
      {"steps", o.local_sampler.kind == diffusion::SamplerKind::kDdim
                    ? o.local_sampler.steps
                    : model->local_schedule().num_timesteps},
      {"global_steps", o.global_sampler.steps},
      {"soft", o.local_sampler.soft},
      {"guidance_weight", o.local_sampler.guidance_weight},
      {"genre", o.genre},
      {"genre_name", pipeline::GenreName(o.genre)},
      {"keyframes", f.sampling.keyframes.empty() ? nlohmann::json(nullptr)
                                                 : nlohmann::json(f.sampling.keyframes)},
      {"num_keyframes", o.keyframes.size()},
      {"threads", slots},
      {"precision", f.precision},
      {"exports", f.exports},
      {"up", f.up},
      {"video", f.video}};
  j["plan"] = {{"song_frames", plan.song_frames}, {"output_frames", plan.output_frames},
               {"local_windows", plan.local_num}, {"global_windows", plan.global_num}, {"flag", plan.flag}};
  j["timings_s"] = {{"model_load", load_seconds}, {"global_stage", progress.global_seconds()},
                    {"local_stage", progress.local_seconds()}};
  out.basename = name;
  out.sidecar_json = j.dump(2) + "\n";
  out.video = f.video;
  out.gif = f.gif;
  if (f.video) {
    if (f.song.empty()) log->warn("--video with --features: no song file, the video is silent");
    out.render.audio_path = f.song;
    out.render.scene.width = f.video_width;
    out.render.scene.height = f.video_height;
  }
  motion::Skeleton skeleton = motion::DefaultSkeleton();
  if (!out.formats.empty() || out.video) {
    if (f.skeleton.empty()) {
      LODGE_ASSIGN_OR_RETURN(skeleton, SkeletonOfBundle(model->bundle(), f.model));
    } else {
      LODGE_ASSIGN_OR_RETURN(skeleton, ResolveSkeleton(SkeletonFlags{f.skeleton, ""}));
    }
  }
  WarnAboutMotion(result, name);
  LODGE_ASSIGN_OR_RETURN(motion::JobOutputFiles files, motion::WriteJobOutputs(f.output_dir, result, skeleton, out));
  log->info("{}: {} frames ({:.1f} s) in {:.1f} s (global {:.1f} s, local {:.1f} s)", files.motion,
            plan.output_frames, plan.output_frames / static_cast<double>(model->config().pipeline.fps),
            progress.global_seconds() + progress.local_seconds(), progress.global_seconds(), progress.local_seconds());
  for (size_t i = 1; i < files.all.size(); ++i) log->info("wrote {}", files.all[i]);
  return OkStatus();
}

}  // namespace

void RegisterGenerateCommand(CLI::App& app) {
  auto f = std::make_shared<GenerateFlags>();
  auto* cmd = app.add_subcommand("generate", "generate a long dance for a song with LODGE");
  cmd->group(kCommandsLocal);
  cmd->footer(std::string(kKeyframesHelp) + "\nExport formats: `lodge export --help`.");
  auto* song = cmd->add_option("song", f->song, "song audio file (WAV, FLAC, OGG, MP3, ...)")
                   ->group(kGroupInput);
  cmd->add_option("--features", f->features,
                  "precomputed (T, 35) music features .npy (`lodge features`)")
      ->excludes(song)
      ->group(kGroupInput);
  cmd->add_option("-m,--model", f->model, "model bundle (.safetensors from `lodge convert`)")
      ->envname("LODGE_MODEL")
      ->required()
      ->group(kGroupModel);
  cmd->add_option("--threads", f->threads,
                  "cores to use, split between windows and threads inside a window (0: all)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber)
      ->group(kGroupModel);
  AddPrecisionFlag(cmd, &f->precision);
  AddSamplingFlags(cmd, &f->sampling);
  cmd->add_option("-o,--output", f->output_dir, "output directory")
      ->required()
      ->group(kGroupOutputs);
  cmd->add_option("--name", f->name, "output file stem (default: the input's stem)")
      ->group(kGroupOutputs);
  cmd->add_option("--export", f->exports, "also write these (comma-separated)")
      ->delimiter(',')
      ->check(ExportFormatValidator())
      ->group(kGroupOutputs);
  AddUpAxisFlag(cmd, &f->up);
  cmd->add_flag("--video", f->video, "also render <name>.mp4 with the song (needs ffmpeg)")
      ->group(kGroupOutputs);
  cmd->add_flag("--gif", f->gif, "with --video: also a small looping <name>.gif preview")
      ->group(kGroupOutputs);
  cmd->add_option("--width", f->video_width, "video frame width (even)")
      ->capture_default_str()
      ->check(CLI::Range(2, 7680))
      ->group(kGroupOutputs);
  cmd->add_option("--height", f->video_height, "video frame height (even)")
      ->capture_default_str()
      ->check(CLI::Range(2, 4320))
      ->group(kGroupOutputs);
  AddDeprecatedAlias(cmd, "--video-width", "--width", &f->video_width);
  AddDeprecatedAlias(cmd, "--video-height", "--height", &f->video_height);
  cmd->add_option("--skeleton", f->skeleton,
                  "rest joints .npy for --export/--video (default: the bundle's)")
      ->group(kGroupModel);
  cmd->callback([f] {
    const Status status = RunGenerate(*f);
    if (!status.ok()) Fail("generate", status);
  });
}

}  // namespace lodge::cli
