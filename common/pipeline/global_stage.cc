#include "common/pipeline/global_stage.h"

#include <algorithm>
#include <memory>
#include <mutex>

#include "common/diffusion/lodge_denoisers.h"
#include "common/motion/motion.h"
#include "common/motion/rotation.h"
#include "common/motion/skeleton.h"
#include "common/pipeline/thread_pool.h"

namespace lodge::pipeline {

using motion::kMotionDims;

diffusion::SamplerOptions GlobalSamplerOptions() {
  diffusion::SamplerOptions o;
  o.kind = diffusion::SamplerKind::kDdim;
  o.guidance = diffusion::GuidanceSchedule::kConstant;
  return o;
}

void ToOutputMotion(const Normalizer& normalizer, float* rows, int64_t n) {
  normalizer.Unnormalize(rows, n);
  for (int64_t r = 0; r < n; ++r)
    motion::Rot6dRoundTrip(rows + r * kMotionDims + motion::kRotationOffset,
                           motion::kNumBodyJoints);
}

namespace {

// One window's sample into out (S, C normalized): the body RunGlobalStage and RunGlobalWindow
// share, so both placements run one code path.
Status SampleGlobalWindow(const LodgeModel& model, diffusion::GlobalDenoiser& net,
                          diffusion::Sampler& sampler, const float* music,
                          const diffusion::SamplerOptions& options, const random::NoiseKey& key,
                          float* out, const diffusion::StepObserver& obs) {
  if (options.kind != diffusion::SamplerKind::kDdim)
    return InvalidArgumentError(
        "global stage: only DDIM is defined for the global network (ddim_sample)");
  net.SetMusic(music);
  return sampler.Run(model.global_schedule(), net, options, nullptr, key, out, obs);
}

}  // namespace

StatusOr<std::vector<GlobalWindowJob>> BuildGlobalWindowJobs(const LodgeModel& model,
                                                             const SongPlan& plan,
                                                             const std::vector<float>& music,
                                                             const GlobalStageOptions& options) {
  const int N = plan.layout.global_window;
  const int dims = model.config().global.cond_dim;
  std::vector<GlobalWindowJob> jobs;
  for (int g = 0; g < plan.global_num; ++g) {
    const int64_t begin = plan.global_windows[static_cast<size_t>(g)].music_begin;
    if ((begin + N) * dims > static_cast<int64_t>(music.size()))
      return InvalidArgumentError("global stage: music array shorter than the plan's windows");
    GlobalWindowJob job;
    job.window_index = g;
    job.frames = N;
    job.music_dims = dims;
    job.music.assign(music.begin() + begin * dims, music.begin() + (begin + N) * dims);
    job.sampler = options.sampler;
    job.noise = {options.seed, kGlobalInvocation, g, plan.global_num, options.generator};
    jobs.push_back(std::move(job));
  }
  return jobs;
}

Status ValidateGlobalWindowJob(const LodgeModel& model, const GlobalWindowJob& job) {
  const auto& cfg = model.config().global;
  if (job.frames != cfg.seq_len)
    return InvalidArgumentError("global task: frames " + std::to_string(job.frames) +
                                ", the model's global window is " + std::to_string(cfg.seq_len));
  if (job.music_dims != cfg.cond_dim)
    return InvalidArgumentError("global task: music_dims " + std::to_string(job.music_dims) +
                                ", the model expects " + std::to_string(cfg.cond_dim));
  if (job.music.size() != static_cast<size_t>(job.frames) * job.music_dims)
    return InvalidArgumentError("global task: music holds " + std::to_string(job.music.size()) +
                                " values, expected " +
                                std::to_string(static_cast<int64_t>(job.frames) * job.music_dims));
  if (job.sampler.kind != diffusion::SamplerKind::kDdim)
    return InvalidArgumentError(
        "global task: only DDIM is defined for the global network (ddim_sample)");
  for (float v : job.music)
    if (!std::isfinite(v))
      return InvalidArgumentError("global task: music holds a non-finite value");
  return OkStatus();
}

StatusOr<std::vector<float>> RunGlobalWindow(const LodgeModel& model, const GlobalWindowJob& job,
                                             int threads, const diffusion::StepObserver& observer) {
  LODGE_RETURN_IF_ERROR(ValidateGlobalWindowJob(model, job));
  const int S = model.config().pipeline.global_sample_len;
  const int C = model.config().global.nfeats;
  if (C != kMotionDims) return InvalidArgumentError("global network nfeats is not 139");
  diffusion::GlobalDenoiser net(model.global_net(), S, std::max(1, threads));
  diffusion::Sampler sampler(S, C, 0);
  std::vector<float> out(static_cast<size_t>(S) * C);
  LODGE_RETURN_IF_ERROR(SampleGlobalWindow(model, net, sampler, job.music.data(), job.sampler,
                                           job.noise, out.data(), observer));
  for (float v : out)
    if (!std::isfinite(v))
      return InternalError("global stage: the sampler produced a non-finite value");
  ToOutputMotion(model.normalizer(), out.data(), S);
  return out;
}

StatusOr<GlobalStageResult> GlobalStageFromWindows(const SongPlan& plan,
                                                   std::vector<std::vector<float>> motions) {
  const int S = plan.layout.global_sample_len;
  if (static_cast<int>(motions.size()) != plan.global_num)
    return InvalidArgumentError("global stage: " + std::to_string(motions.size()) +
                                " window results, the plan has " + std::to_string(plan.global_num));
  GlobalStageResult result;
  result.windows = plan.global_num;
  result.rows = S;
  result.motion.reserve(static_cast<size_t>(plan.global_num) * S * kMotionDims);
  for (size_t g = 0; g < motions.size(); ++g) {
    if (motions[g].size() != static_cast<size_t>(S) * kMotionDims)
      return InvalidArgumentError("global stage: window " + std::to_string(g) + " result holds " +
                                  std::to_string(motions[g].size()) + " values, expected " +
                                  std::to_string(S * kMotionDims));
    result.motion.insert(result.motion.end(), motions[g].begin(), motions[g].end());
  }
  return result;
}

StatusOr<GlobalStageResult> RunGlobalStage(const LodgeModel& model, const SongPlan& plan,
                                           const std::vector<float>& music,
                                           const GlobalStageOptions& options) {
  const int S = plan.layout.global_sample_len;
  const int N = plan.layout.global_window;
  const int dims = model.config().global.cond_dim;
  const int C = model.config().global.nfeats;
  if (C != kMotionDims) return InvalidArgumentError("global network nfeats is not 139");
  for (const GlobalWindow& w : plan.global_windows)
    if ((w.music_begin + N) * dims > static_cast<int64_t>(music.size()))
      return InvalidArgumentError("global stage: music array shorter than the plan's windows");
  GlobalStageResult result;
  result.windows = plan.global_num;
  result.rows = S;
  result.normalized.assign(static_cast<size_t>(plan.global_num) * S * C, 0.0f);
  const ThreadSplit split = SplitThreads(ResolveThreads(options.threads), plan.global_num);
  const int threads = split.windows;
  // One denoiser + sampler per worker thread, allocated once.
  std::vector<std::unique_ptr<diffusion::GlobalDenoiser>> nets;
  std::vector<std::unique_ptr<diffusion::Sampler>> samplers;
  for (int w = 0; w < threads; ++w) {
    nets.push_back(
        std::make_unique<diffusion::GlobalDenoiser>(model.global_net(), S, split.per_window));
    samplers.push_back(std::make_unique<diffusion::Sampler>(S, C, 0));
  }
  const diffusion::SamplerOptions& sampler_options = options.sampler;
  if (sampler_options.kind != diffusion::SamplerKind::kDdim)
    return InvalidArgumentError(
        "global stage: only DDIM is defined for the global network (ddim_sample)");
  std::mutex progress_mu;
  int done = 0;
  const Status sampled = ParallelFor(plan.global_num, threads, [&](int g, int worker) -> Status {
    const random::NoiseKey key{options.seed, kGlobalInvocation, g, plan.global_num,
                               options.generator};
    diffusion::StepObserver obs;
    if (options.observer)
      obs = [&, g](const diffusion::StepInfo& s) { return options.observer(g, s); };
    LODGE_RETURN_IF_ERROR(SampleGlobalWindow(
        model, *nets[worker], *samplers[worker],
        music.data() + plan.global_windows[static_cast<size_t>(g)].music_begin * dims,
        sampler_options, key, result.normalized.data() + static_cast<int64_t>(g) * S * C, obs));
    if (options.on_window) {
      std::lock_guard<std::mutex> lock(progress_mu);
      options.on_window(++done, plan.global_num);
    }
    return OkStatus();
  });
  LODGE_RETURN_IF_ERROR(sampled);
  for (float v : result.normalized)
    if (!std::isfinite(v))
      return InternalError("global stage: the sampler produced a non-finite value");
  result.motion = result.normalized;
  ToOutputMotion(model.normalizer(), result.motion.data(),
                 static_cast<int64_t>(plan.global_num) * S);
  return result;
}

std::vector<float> KeyMotions(const SongPlan& plan, const GlobalStageResult& global, int window) {
  const LocalWindow& w = plan.local_windows[static_cast<size_t>(window)];
  const int P = plan.layout.primitive_len, S = global.rows;
  const int key_rows = 3 * P;
  const int r = plan.locals_per_global();
  const bool tail =
      plan.flag != 0 && plan.global_num >= 2 && w.global_window == plan.global_num - 1;
  const int first_slot = tail ? r - plan.flag : 0;
  const bool overwrite = w.global_window > 0 && w.slot == first_slot;
  std::vector<float> out(static_cast<size_t>(key_rows) * kMotionDims);
  for (int m = 0; m < key_rows; ++m) {
    const int row = 3 * P * w.slot + P / 2 + m;
    int g = w.global_window, src = row;
    if (overwrite &&
        row < 3 * P * w.slot + P) {  // inside chunk 3k, replaced by G_{g-1}'s last chunk
      g -= 1;
      src = S - P + (row - 3 * P * w.slot);
    }
    const float* from = global.motion.data() + (static_cast<int64_t>(g) * S + src) * kMotionDims;
    std::copy(from, from + kMotionDims, out.begin() + static_cast<int64_t>(m) * kMotionDims);
  }
  return out;
}

}  // namespace lodge::pipeline
