// `lodge generate`: a song (or its features) -> a long dance, in one process.
//
//   lodge generate <song | --features F.npy> -m M.safetensors [sampling flags: sampling_flags.h]
//       [--threads N] [--name NAME] [--export bvh,smplx-npz,joints] [--up y|z]
//       [--video [--gif] [--width W --height H]] [--skeleton J.npy] -o OUTDIR
//
// Writes OUTDIR/<name>.npy, (T, 139) float32 in the official layout (improved: T = song frames;
// official: floor(T/256)*256), the job record OUTDIR/<name>.json (docs/job-record.md), the
// chosen exports and, with --video, <name>.mp4 with the song (common/motion_export/job_outputs.h).
// Progress: a bar on a terminal (stage, windows, sampler steps, ETA), plain log lines
// otherwise.
//
// RunGenerate, top to bottom: CheckFlags -> LoadFeatures -> LoadModel -> DescribeSong (the
// options from the flags shared with `lodge submit` (ResolveSampling), the plan, the JobSpec
// (transport::GenerateOptionsToJobSpec)) -> RunSong -> WriteOutputs.
//
// RunSong runs the job through the cluster code in this process: local_cluster::RunInProcess
// = a Coordinator with the PipelineBackend (global stage, stitching, the job record; it is
// handed DescribeSong's plan, so the song is planned once) and N in-process Workers with the
// PipelineExecutor (one local window each at a time) over inproc://; --threads cores (0: all)
// are split between N = min(cores, local windows) workers and cores / N intra-op threads per
// window (pipeline::SplitThreads). The job store is SQLite ":memory:"; the coordinator's own
// copy of the output goes to a temp dir OUTDIR/.lodge-generate-XXXXXX that is removed
// afterwards, so nothing but the files above is left. WriteOutputs writes the coordinator's
// record with this copy's "outputs" and "run" (pipeline::AmendJobRecord), as `lodge get` does
// with the cluster's.
#include <stdlib.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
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
#include "common/motion_export/job_outputs.h"
#include "common/pipeline/generate.h"
#include "common/pipeline/job_record.h"
#include "common/pipeline/step_progress.h"
#include "common/pipeline/thread_pool.h"
#include "common/pipeline_wire/job_spec_convert.h"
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
  std::string precision = "fp32";    // nn::ops::Precision of the networks' GEMMs
  std::vector<std::string> exports;  // bvh | smplx-npz | joints
  std::string up = motion::UpAxisName(motion::ExportOptions().up);
  bool video = false;
  bool gif = false;
  int video_width = motion::SceneOptions().width;
  int video_height = motion::SceneOptions().height;
  std::string skeleton;  // rest joints .npy for exports/video (default: the bundle's)
};

// Step 2: features from --features (T, 35) .npy (float32 or float64) or from the song.
Status LoadFeatures(const GenerateFlags& f, std::vector<float>* out, int64_t* frames, int* dims) {
  if (!f.features.empty()) {
    LODGE_ASSIGN_OR_RETURN(NpyArray a, ReadNpy(f.features));
    if (a.shape.size() != 2)
      return InvalidArgumentError("--features " + f.features + ": expected a (T, 35) array, got " +
                                  a.ShapeString());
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
  ProgressReporter(const pipeline::StepProgress* steps, int64_t global_total,
                   int local_steps_per_window)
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
    if (info.state() == v1::JOB_SUCCEEDED)
      local_seconds_ = std::chrono::duration<double>(now - local_start_).count();
    const char* stage = local ? "local" : "global";
    const bool new_stage = stage_ != stage;
    if (new_stage) {
      stage_ = stage;
      if (tty_ && !first_) std::fputc('\n', stderr);
      first_ = false;
    }
    const int64_t total = local ? std::max<int64_t>(1, static_cast<int64_t>(info.windows_total()) *
                                                           local_steps_per_window_)
                                : global_total_;
    const int64_t done =
        std::min(total, (local ? steps_->local_steps : steps_->global_steps).load());
    const double elapsed =
        std::chrono::duration<double>(now - (local ? local_start_ : start_)).count();
    const double frac = static_cast<double>(done) / static_cast<double>(total);
    const double eta = frac > 0 ? elapsed * (1 - frac) / frac : -1;
    const int windows_done = std::max(0, info.windows_done());
    if (tty_) {
      constexpr int kWidth = 30;
      const int filled = static_cast<int>(frac * kWidth);
      std::string line = std::string("\r") + (local ? "local " : "global") + " [" +
                         std::string(static_cast<size_t>(filled), '#') +
                         std::string(static_cast<size_t>(kWidth - filled), '.') + "]";
      if (local)
        line +=
            " windows " + std::to_string(windows_done) + "/" + std::to_string(info.windows_total());
      line += " steps " + std::to_string(done) + "/" + std::to_string(total);
      char tail[32];
      if (eta >= 0)
        std::snprintf(tail, sizeof tail, "  ETA %4.0fs ", eta);
      else
        std::snprintf(tail, sizeof tail, "  ETA    ?s ");
      std::fputs((line + tail).c_str(), stderr);
      std::fflush(stderr);
    } else if (new_stage || windows_done != logged_windows_) {
      logged_windows_ = windows_done;
      if (!local)
        GetLogger("cli")->info("global stage (key motions of the whole song)...");
      else
        GetLogger("cli")->info("local: windows {}/{}, steps {}/{}, ETA {:.0f} s", windows_done,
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

// Step 1: the flags that need no file; the output options they give (basename and record
// are set later).
StatusOr<motion::JobOutputOptions> CheckFlags(const GenerateFlags& f) {
  if (f.song.empty() == f.features.empty())
    return InvalidArgumentError("give exactly one of a song file or --features F.npy");
  if (f.model.empty())
    return InvalidArgumentError("--model is required (a bundle from `lodge convert`)");
  if (f.output_dir.empty())
    return InvalidArgumentError("-o/--output is required (an output directory)");
  if (f.threads < 0) return InvalidArgumentError("--threads must be >= 0 (0: all cores)");
  if (f.gif && !f.video) return InvalidArgumentError("--gif needs --video");
  if (f.name.find('/') != std::string::npos)
    return InvalidArgumentError("--name " + f.name + ": must be a file name without '/'");
  motion::JobOutputOptions out;
  LODGE_ASSIGN_OR_RETURN(out.formats, ParseExportList(f.exports));
  LODGE_ASSIGN_OR_RETURN(out.exports.up, motion::ParseUpAxis(f.up));
  out.video = f.video;
  out.gif = f.gif;
  if (f.video) {
    if (f.song.empty())
      GetLogger("cli")->warn("--video with --features: no song file, the video is silent");
    out.render.audio_path = f.song;
    out.render.scene.width = f.video_width;
    out.render.scene.height = f.video_height;
  }
  return out;
}

// Step 3: the model, timed for the record. (An untrained bundle is announced once, by
// Bundle::Open.)
StatusOr<std::shared_ptr<const pipeline::LodgeModel>> LoadModel(const GenerateFlags& f,
                                                                double* seconds) {
  const auto t0 = std::chrono::steady_clock::now();
  const StatusOr<nn::ops::Precision> precision = nn::ops::ParsePrecision(f.precision);
  if (!precision.ok()) return precision.status().WithContext("--precision");
  LODGE_ASSIGN_OR_RETURN(std::shared_ptr<const pipeline::LodgeModel> model,
                         pipeline::LodgeModel::Load(f.model, *precision));
  *seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return model;
}

// One song described once: the options the flags give, its plan, and the JobSpec the
// in-process coordinator runs (the one `lodge submit` with the same flags sends).
struct SongJob {
  std::string name;    // output stem
  std::string source;  // the song or --features file
  pipeline::GenerateOptions options;
  pipeline::SongPlan plan;
  v1::JobSpec spec;
};

// The song's music features, (frames, dims) row-major.
struct Features {
  std::vector<float> data;
  int64_t frames = 0;
  int dims = 0;
};

// Step 4: the features -> options, plan and spec; the checks `pipeline::Generate` makes, with
// its messages, before the global stage.
StatusOr<SongJob> DescribeSong(const GenerateFlags& f, const pipeline::LodgeModel& model,
                               const Features& features) {
  const std::vector<float>& feats = features.data;
  const int64_t frames = features.frames;
  const int dims = features.dims;
  const bundle::BundleConfig& config = model.config();
  SongJob job;
  LODGE_ASSIGN_OR_RETURN(job.options,
                         ResolveSampling(f.sampling, config.local.num_genres, config.pipeline.fps));
  job.options.threads = f.threads;
  LODGE_RETURN_IF_ERROR(
      pipeline::ValidateFeatures(feats.data(), frames, dims, config.global.cond_dim)
          .WithContext(f.features.empty() ? f.song : "--features " + f.features));
  LODGE_ASSIGN_OR_RETURN(job.plan, pipeline::PlanSong(frames, config.pipeline, job.options.mode));
  LODGE_RETURN_IF_ERROR(pipeline::ValidateKeyframes(job.plan, job.options.keyframes));
  job.source = f.features.empty() ? f.song : f.features;
  job.name = f.name.empty() ? std::filesystem::path(job.source).stem().string() : f.name;
  job.spec.set_song(job.name);
  const std::vector<uint8_t> npy = SerializeNpy(MakeNpyFloat32({frames, dims}, feats.data()));
  job.spec.set_features_npy(std::string(npy.begin(), npy.end()));
  transport::GenerateOptionsToJobSpec(job.options, &job.spec);
  return job;
}

// What the in-process cluster gives back.
struct SongRun {
  motion::Motion motion;
  std::string record_json;  // the coordinator's job record (docs/job-record.md)
  int threads = 0;
  double global_seconds = 0, local_seconds = 0;
};

// Step 5: the job through the cluster code in this process (the file comment), with the
// progress display; the coordinator's copy goes to a temp dir under -o, removed here.
StatusOr<SongRun> RunSong(const GenerateFlags& f,
                          const std::shared_ptr<const pipeline::LodgeModel>& model,
                          const SongJob& job) {
  // The in-process cluster's info lines (workers connecting, job submitted, ...) are internals
  // of `lodge generate`: only its warnings and errors show, unless --log-level asks for debug.
  for (const char* logger_name : {"coordinator", "worker"}) {
    auto l = GetLogger(logger_name);
    if (l->level() == spdlog::level::info) l->set_level(spdlog::level::warn);
  }
  SongRun run;
  run.threads = pipeline::ResolveThreads(job.options.threads);
  pipeline::StepProgress steps;
  coordinator::PipelineBackend backend(model, run.threads, &steps, job.plan);  // planned once
  worker::PipelineExecutor executor(model, &steps);
  LODGE_RETURN_IF_ERROR(MakeDirectories(f.output_dir));
  LODGE_ASSIGN_OR_RETURN(std::unique_ptr<ScratchDir> scratch, ScratchDir::Create(f.output_dir));
  local_cluster::LocalClusterOptions lopt;
  // The cores are split between local windows side by side and each window's intra-op threads
  // (the global stage does the same with its windows in the backend).
  const pipeline::ThreadSplit split = pipeline::SplitThreads(run.threads, job.plan.local_num);
  lopt.workers = split.windows;
  lopt.capacity = 1;
  lopt.threads = split.per_window;
  lopt.output_dir = scratch->path();
  // In-process workers cannot be lost silently (heartbeats still run); a full-size DDPM window
  // (1000 steps) on a slow machine must not hit the cluster's 30-minute per-segment deadline.
  lopt.segment_deadline = std::chrono::hours(24);
  const diffusion::SamplerOptions& local = job.options.local_sampler;
  const int local_steps = local.kind == diffusion::SamplerKind::kDdim
                              ? local.steps
                              : model->local_schedule().num_timesteps;
  ProgressReporter progress(
      &steps, static_cast<int64_t>(job.plan.global_num) * job.options.global_sampler.steps,
      local_steps);
  lopt.on_progress = [&progress](const v1::JobInfo& info) { progress(info); };
  lopt.progress_interval = std::chrono::milliseconds(1000);
  lopt.record_json = &run.record_json;
  auto bytes = local_cluster::RunInProcess(backend, executor, job.spec, lopt);
  progress.Finish();
  scratch.reset();
  if (!bytes.ok()) return bytes.status();
  const std::string what = "stitched motion of " + job.name;
  LODGE_ASSIGN_OR_RETURN(NpyArray stitched, ParseNpy(bytes->data(), bytes->size(), what));
  const int64_t frames = job.plan.output_frames;
  if (stitched.shape != std::vector<int64_t>{frames, motion::kMotionDims} ||
      stitched.dtype != NpyDtype::kFloat32) {
    return InternalError(what + " is " + stitched.ShapeString() + ", expected (" +
                         std::to_string(frames) + ", 139) float32");
  }
  run.motion.frames = frames;
  run.motion.data = stitched.ToFloat();
  run.global_seconds = progress.global_seconds();
  run.local_seconds = progress.local_seconds();
  return run;
}

// Step 6: <name>.npy, the record (the coordinator's, with this copy's outputs and run) and
// the exports / video.
Status WriteOutputs(const GenerateFlags& f, const pipeline::LodgeModel& model, const SongJob& job,
                    const SongRun& run, double load_seconds, motion::JobOutputOptions out) {
  pipeline::JobRecordRun record_run;
  record_run.by = "lodge generate";
  record_run.source = job.source;
  record_run.model_path = f.model;
  record_run.keyframes = f.sampling.keyframes;
  record_run.threads = run.threads;
  record_run.timings_s = {{"model_load", load_seconds},
                          {"global_stage", run.global_seconds},
                          {"local_stage", run.local_seconds}};
  LODGE_ASSIGN_OR_RETURN(
      out.sidecar_json,
      pipeline::AmendJobRecord(run.record_json, RecordOutputsOf(f.exports, f.up, f.video),
                               &record_run, "job record of " + job.name));
  out.basename = job.name;
  motion::Skeleton skeleton = motion::DefaultSkeleton();
  if (!out.formats.empty() || out.video) {
    if (f.skeleton.empty()) {
      LODGE_ASSIGN_OR_RETURN(skeleton, SkeletonOfBundle(model.bundle(), f.model));
    } else {
      LODGE_ASSIGN_OR_RETURN(skeleton, ResolveSkeleton(SkeletonFlags{f.skeleton, ""}));
    }
  }
  WarnAboutMotion(run.motion, job.name);
  LODGE_ASSIGN_OR_RETURN(motion::JobOutputFiles files,
                         motion::WriteJobOutputs(f.output_dir, run.motion, skeleton, out));
  auto log = GetLogger("cli");
  const double fps = model.config().pipeline.fps;
  log->info("{}: {} frames ({:.1f} s) in {:.1f} s (global {:.1f} s, local {:.1f} s)", files.motion,
            run.motion.frames, static_cast<double>(run.motion.frames) / fps,
            run.global_seconds + run.local_seconds, run.global_seconds, run.local_seconds);
  for (size_t i = 1; i < files.all.size(); ++i) log->info("wrote {}", files.all[i]);
  return OkStatus();
}

Status RunGenerate(const GenerateFlags& f) {
  LODGE_ASSIGN_OR_RETURN(motion::JobOutputOptions out, CheckFlags(f));
  Features features;
  LODGE_RETURN_IF_ERROR(LoadFeatures(f, &features.data, &features.frames, &features.dims));
  double load_seconds = 0;
  LODGE_ASSIGN_OR_RETURN(std::shared_ptr<const pipeline::LodgeModel> model,
                         LoadModel(f, &load_seconds));
  LODGE_ASSIGN_OR_RETURN(const SongJob job, DescribeSong(f, *model, features));
  LODGE_ASSIGN_OR_RETURN(const SongRun run, RunSong(f, model, job));
  return WriteOutputs(f, *model, job, run, load_seconds, std::move(out));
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
