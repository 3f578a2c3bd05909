// `lodge generate`: a song (or its features) -> a long dance, in one process.
//
//   lodge generate <song | --features F.npy> --model M.safetensors [--seed S] [--genre G|id]
//       [--sampler ddim|ddpm] [--steps K] [--soft s] [--compat official|improved]
//       [--keyframes K.json] [--noise default|ctrnorm1] [--threads N] [--name NAME] -o OUTDIR
//
// Writes OUTDIR/<name>.npy, (T, 139) float32 in the official layout (improved: T = song frames;
// official: floor(T/256)*256), and OUTDIR/<name>.json (model hash, seed, options, plan, timings,
// an untrained warning for random bundles). Progress: a bar on a terminal (stage, windows,
// steps, ETA), plain log lines otherwise. The work is common/pipeline/generate.h; this file maps
// flags onto GenerateOptions (defaults live there and in diffusion/sampler_options.h).
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <optional>
#include <string>

#include "cli/command.h"
#include "common/base/file_util.h"
#include "common/base/logging.h"
#include "common/base/npy.h"
#include "common/features/music_features.h"
#include "common/pipeline/generate.h"
#include "common/pipeline/genre.h"
#include "common/pipeline/thread_pool.h"

namespace lodge::cli {
namespace {

struct GenerateFlags {
  std::string song;
  std::string features;
  std::string model;
  std::string output_dir;
  std::string name;
  uint64_t seed = 0;
  std::string genre;
  std::string sampler = diffusion::SamplerKindName(diffusion::SamplerOptions().kind);
  std::optional<int> steps;
  std::optional<float> soft;
  std::string compat = pipeline::CompatModeName(pipeline::GenerateOptions().mode);
  std::string keyframes;
  std::string noise = random::NoiseGeneratorName(pipeline::GenerateOptions().generator);
  int threads = pipeline::GenerateOptions().threads;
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

// Renders progress: a one-line bar on a terminal, a log line per finished window otherwise.
class ProgressReporter {
 public:
  ProgressReporter() : tty_(::isatty(STDERR_FILENO) == 1), start_(std::chrono::steady_clock::now()) {}
  void operator()(const pipeline::Progress& p) {
    std::lock_guard<std::mutex> lock(mu_);
    if (stage_ != p.stage) {
      stage_ = p.stage;
      stage_start_ = std::chrono::steady_clock::now();
      if (tty_ && !first_) std::fputc('\n', stderr);
      first_ = false;
    }
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - stage_start_).count();
    const double frac = p.steps_total > 0 ? static_cast<double>(p.steps_done) / p.steps_total : 0.0;
    const double eta = frac > 0 ? elapsed * (1 - frac) / frac : 0.0;
    if (tty_) {
      constexpr int kWidth = 30;
      const int filled = static_cast<int>(frac * kWidth);
      std::fprintf(stderr, "\r%-6s [%s%s] windows %d/%d  steps %lld/%lld  ETA %4.0fs", p.stage,
                   std::string(static_cast<size_t>(filled), '#').c_str(),
                   std::string(static_cast<size_t>(kWidth - filled), '.').c_str(), p.windows_done, p.windows_total,
                   static_cast<long long>(p.steps_done), static_cast<long long>(p.steps_total), eta);
      std::fflush(stderr);
    } else if (p.windows_done != last_windows_ || p.steps_done == 0) {
      last_windows_ = p.windows_done;
      GetLogger("cli")->info("{}: windows {}/{}, steps {}/{}, ETA {:.0f} s", p.stage, p.windows_done, p.windows_total,
                             p.steps_done, p.steps_total, eta);
    }
  }
  void Finish() {
    if (tty_ && !first_) std::fputc('\n', stderr);
  }

 private:
  std::mutex mu_;
  bool tty_;
  bool first_ = true;
  int last_windows_ = -1;
  std::string stage_;
  std::chrono::steady_clock::time_point start_, stage_start_;
};

Status RunGenerate(const GenerateFlags& f) {
  if (f.song.empty() == f.features.empty())
    return InvalidArgumentError("give exactly one of a song file or --features F.npy");
  if (f.model.empty()) return InvalidArgumentError("--model is required (a bundle from `lodge convert`)");
  if (f.output_dir.empty()) return InvalidArgumentError("-o/--output is required (an output directory)");
  if (f.threads < 0) return InvalidArgumentError("--threads must be >= 0 (0: all cores)");

  pipeline::GenerateOptions o;
  LODGE_ASSIGN_OR_RETURN(o.mode, pipeline::ParseCompatMode(f.compat, "--compat"));
  LODGE_ASSIGN_OR_RETURN(o.generator, random::ParseNoiseGenerator(f.noise, "--noise"));
  LODGE_ASSIGN_OR_RETURN(o.local_sampler.kind, diffusion::ParseSamplerKind(f.sampler, "--sampler"));
  if (o.local_sampler.kind == diffusion::SamplerKind::kDdpm)
    o.local_sampler.guidance = diffusion::GuidanceSchedule::kDdpmClip;  // p_mean_variance
  if (f.steps) {
    if (o.local_sampler.kind == diffusion::SamplerKind::kDdpm)
      return InvalidArgumentError("--steps applies to --sampler ddim only (DDPM runs the schedule's 1000 steps)");
    o.local_sampler.steps = *f.steps;
    o.global_sampler.steps = *f.steps;  // both stages are DDIM with the same step count
  }
  if (f.soft) o.local_sampler.soft = *f.soft;
  LODGE_RETURN_IF_ERROR(diffusion::ValidateSamplerOptions(o.local_sampler).WithContext("--steps/--soft"));
  o.seed = f.seed;
  o.threads = f.threads;

  std::vector<float> feats;
  int64_t frames = 0;
  int dims = 0;
  LODGE_RETURN_IF_ERROR(LoadFeatures(f, &feats, &frames, &dims));

  auto log = GetLogger("cli");
  const auto t_load = std::chrono::steady_clock::now();
  LODGE_ASSIGN_OR_RETURN(std::shared_ptr<const pipeline::LodgeModel> model, pipeline::LodgeModel::Load(f.model));
  const double load_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_load).count();
  if (model->bundle().untrained())
    log->warn("{}: this bundle is RANDOM and UNTRAINED; the output is not a dance", f.model);
  o.genre = 0;
  if (!f.genre.empty()) {
    LODGE_ASSIGN_OR_RETURN(o.genre, pipeline::ParseGenre(f.genre, model->config().local.num_genres, "--genre"));
  }
  LODGE_RETURN_IF_ERROR(pipeline::ValidateFeatures(feats.data(), frames, dims, model->config().global.cond_dim)
                            .WithContext(f.features.empty() ? f.song : "--features " + f.features));
  if (!f.keyframes.empty()) {
    LODGE_ASSIGN_OR_RETURN(o.keyframes, pipeline::LoadKeyframes(f.keyframes, model->config().pipeline.fps));
  }
  ProgressReporter progress;
  o.on_progress = [&progress](const pipeline::Progress& p) { progress(p); };
  auto result = pipeline::Generate(*model, feats.data(), frames, dims, o);
  progress.Finish();
  if (!result.ok()) return result.status();

  const std::string source = f.features.empty() ? f.song : f.features;
  const std::string name = f.name.empty() ? std::filesystem::path(source).stem().string() : f.name;
  LODGE_RETURN_IF_ERROR(MakeDirectories(f.output_dir));
  const std::string npy = (std::filesystem::path(f.output_dir) / (name + ".npy")).string();
  const std::string sidecar = (std::filesystem::path(f.output_dir) / (name + ".json")).string();
  LODGE_RETURN_IF_ERROR(WriteNpy(npy, MakeNpyFloat32({result->plan.output_frames, 139}, result->motion.data())));

  const pipeline::SongPlan& plan = result->plan;
  nlohmann::json j;
  j["format"] = "lodge-motion";
  j["format_version"] = 1;
  j["lodge_version"] = LODGE_VERSION;
  j["motion_file"] = std::filesystem::path(npy).filename().string();
  j["shape"] = {plan.output_frames, 139};
  j["layout"] = "contact 4 | root x,y,z 3 | 22 joints x 6D 132 (official LODGE layout, unnormalized)";
  j["fps"] = model->config().pipeline.fps;
  j["source"] = source;
  j["model"] = {{"path", f.model}, {"hash", model->bundle().model_hash()}, {"untrained", model->bundle().untrained()}};
  if (model->bundle().untrained()) j["warning"] = "random, untrained bundle: the output is not a dance";
  j["seed"] = f.seed;
  j["options"] = {{"compat", pipeline::CompatModeName(o.mode)},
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
                  {"keyframes", f.keyframes.empty() ? nlohmann::json(nullptr) : nlohmann::json(f.keyframes)},
                  {"num_keyframes", o.keyframes.size()},
                  {"threads", pipeline::ResolveThreads(o.threads)}};
  j["plan"] = {{"song_frames", plan.song_frames}, {"output_frames", plan.output_frames},
               {"local_windows", plan.local_num}, {"global_windows", plan.global_num}, {"flag", plan.flag}};
  j["timings_s"] = {{"model_load", load_seconds}, {"global_stage", result->global_seconds},
                    {"local_stage", result->local_seconds}};
  LODGE_RETURN_IF_ERROR(WriteFileAtomically(sidecar, j.dump(2) + "\n"));
  log->info("{}: {} frames ({:.1f} s) in {:.1f} s (global {:.1f} s, local {:.1f} s)", npy, plan.output_frames,
            plan.output_frames / static_cast<double>(model->config().pipeline.fps),
            result->global_seconds + result->local_seconds, result->global_seconds, result->local_seconds);
  return OkStatus();
}

}  // namespace

void RegisterGenerateCommand(CLI::App& app) {
  auto f = std::make_shared<GenerateFlags>();
  auto* cmd = app.add_subcommand("generate", "generate a long dance for a song with LODGE");
  cmd->add_option("song", f->song, "song audio file (or use --features)");
  cmd->add_option("--features", f->features, "precomputed (T, 35) music features .npy (`lodge features`)");
  cmd->add_option("-m,--model", f->model, "model bundle (.safetensors from `lodge convert`)")->envname("LODGE_MODEL");
  cmd->add_option("-o,--output", f->output_dir, "output directory");
  cmd->add_option("--name", f->name, "output file stem (default: the input's stem)");
  cmd->add_option("--seed", f->seed, "noise seed")->capture_default_str();
  cmd->add_option("--genre", f->genre, "genre name (Breaking, Popping, ...) or id 0-15 (default 0)");
  cmd->add_option("--sampler", f->sampler, "ddim | ddpm")->capture_default_str();
  cmd->add_option("--steps", f->steps, "DDIM steps of both stages (default 50, as the official code)");
  cmd->add_option("--soft", f->soft, "soft-cue fraction in [0, 1] (default 1.0, the README command)");
  cmd->add_option("--compat", f->compat, "official | improved (see README)")->capture_default_str();
  cmd->add_option("--keyframes", f->keyframes, "JSON file of poses to pin (see common/pipeline/keyframes.h)");
  cmd->add_option("--noise", f->noise, "default (Philox + Box-Muller) | ctrnorm1 (golden parity)")
      ->capture_default_str();
  cmd->add_option("--threads", f->threads, "worker threads (0: all cores)")->capture_default_str();
  cmd->callback([f] {
    const Status status = RunGenerate(*f);
    if (!status.ok()) Fail("generate", status);
  });
}

}  // namespace lodge::cli
