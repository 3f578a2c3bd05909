#include "common/pipeline/generate.h"

#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>

#include "common/motion/motion.h"
#include "common/pipeline/constraints.h"
#include "common/pipeline/thread_pool.h"

namespace lodge::pipeline {

Status ValidateFeatures(const float* f, int64_t frames, int dims, int expected_dims) {
  if (dims != expected_dims)
    return InvalidArgumentError("features: " + std::to_string(dims) +
                                " dims per frame, the model expects " +
                                std::to_string(expected_dims) + " (LODGE 35-dim music features)");
  if (frames <= 0) return InvalidArgumentError("features: no frames");
  for (int64_t i = 0; i < frames * dims; ++i)
    if (!std::isfinite(f[i]))
      return InvalidArgumentError("features: frame " + std::to_string(i / dims) + " dim " +
                                  std::to_string(i % dims) + " is not finite");
  return OkStatus();
}

diffusion::SamplerOptions DefaultLocalSamplerOptions() { return diffusion::SamplerOptions(); }

StatusOr<std::vector<SegmentJob>> BuildSegmentJobs(const LodgeModel& model, const SongPlan& plan,
                                                   const std::vector<float>& music,
                                                   const GlobalStageResult& global,
                                                   const GenerateOptions& options,
                                                   std::vector<std::vector<float>>* key_motions) {
  const int n = plan.layout.local_window;
  const int dims = model.config().local.cond_dim;
  std::vector<SegmentJob> jobs;
  if (key_motions) key_motions->clear();
  for (const LocalWindow& w : plan.local_windows) {
    SegmentJob job;
    job.window_index = w.index;
    job.frames = n;
    job.music_dims = dims;
    if ((w.music_begin + n) * dims > static_cast<int64_t>(music.size()))
      return InternalError("segment jobs: music array shorter than the plan");
    job.music.assign(music.begin() + w.music_begin * dims,
                     music.begin() + (w.music_begin + n) * dims);
    std::vector<float> keys = KeyMotions(plan, global, w.index);
    if (key_motions) key_motions->push_back(keys);
    LODGE_ASSIGN_OR_RETURN(job.constraint,
                           BuildWindowConstraint(model.normalizer(), keys.data(), n));
    job.genre = options.genre;
    job.sampler = options.local_sampler;
    job.noise = {options.seed, kLocalInvocation, w.index, plan.local_num, options.generator};
    jobs.push_back(std::move(job));
  }
  LODGE_RETURN_IF_ERROR(ApplyKeyframes(plan, model.normalizer(), options.keyframes, jobs));
  return jobs;
}

StatusOr<std::vector<SegmentResult>> RunSegments(
    const LodgeModel& model, const std::vector<SegmentJob>& jobs, int threads,
    const std::function<void(const Progress&)>& on_progress) {
  const int num = static_cast<int>(jobs.size());
  const ThreadSplit split = SplitThreads(ResolveThreads(threads), num);
  threads = split.windows;
  std::vector<SegmentWorkspacePtr> spaces;
  for (int t = 0; t < threads; ++t) spaces.push_back(MakeSegmentWorkspace(model, split.per_window));
  std::vector<SegmentResult> results(jobs.size());
  std::mutex mu;
  Progress progress{"local", 0, num, 0, 0};
  for (const SegmentJob& j : jobs)
    progress.steps_total +=
        diffusion::Sampler::NumSteps(j.sampler, model.local_schedule().num_timesteps);
  StepCallback on_step;
  if (on_progress)
    on_step = [&](int, int) {
      std::lock_guard<std::mutex> lock(mu);
      ++progress.steps_done;
      on_progress(progress);
      return true;
    };
  const Status sampled = ParallelFor(num, threads, [&](int i, int worker) -> Status {
    LODGE_ASSIGN_OR_RETURN(results[static_cast<size_t>(i)],
                           RunSegment(model, jobs[static_cast<size_t>(i)],
                                      spaces[static_cast<size_t>(worker)].get(), on_step));
    if (on_progress) {
      std::lock_guard<std::mutex> lock(mu);
      ++progress.windows_done;
      on_progress(progress);
    }
    return OkStatus();
  });
  LODGE_RETURN_IF_ERROR(sampled);
  return results;
}

StatusOr<GenerateResult> Generate(const LodgeModel& model, const float* features, int64_t frames,
                                  int dims, const GenerateOptions& options) {
  const auto& cfg = model.config();
  LODGE_RETURN_IF_ERROR(ValidateFeatures(features, frames, dims, cfg.global.cond_dim));
  if (options.genre < 0 || options.genre >= cfg.local.num_genres)
    return InvalidArgumentError("genre " + std::to_string(options.genre) + " outside [0, " +
                                std::to_string(cfg.local.num_genres) + ")");
  GenerateResult r;
  LODGE_ASSIGN_OR_RETURN(r.plan, PlanSong(frames, cfg.pipeline, options.mode));
  LODGE_RETURN_IF_ERROR(ValidateKeyframes(r.plan, options.keyframes));
  const std::vector<float> music = PlanMusic(r.plan, features, dims);

  auto t0 = std::chrono::steady_clock::now();
  GlobalStageOptions gopt;
  gopt.sampler = options.global_sampler;
  gopt.seed = options.seed;
  gopt.generator = options.generator;
  gopt.threads = options.threads;
  if (options.on_progress) {
    const int64_t steps =
        diffusion::Sampler::NumSteps(options.global_sampler, model.global_schedule().num_timesteps);
    gopt.on_window = [&, steps](int done, int total) {
      options.on_progress({"global", done, total, done * steps, total * steps});
    };
  }
  LODGE_ASSIGN_OR_RETURN(r.global, RunGlobalStage(model, r.plan, music, gopt));
  auto t1 = std::chrono::steady_clock::now();
  LODGE_ASSIGN_OR_RETURN(r.jobs,
                         BuildSegmentJobs(model, r.plan, music, r.global, options, &r.key_motions));
  LODGE_ASSIGN_OR_RETURN(r.segments,
                         RunSegments(model, r.jobs, options.threads, options.on_progress));
  LODGE_ASSIGN_OR_RETURN(r.motion, Stitch(r.plan, r.segments));
  auto t2 = std::chrono::steady_clock::now();
  r.global_seconds = std::chrono::duration<double>(t1 - t0).count();
  r.local_seconds = std::chrono::duration<double>(t2 - t1).count();
  return r;
}

}  // namespace lodge::pipeline
