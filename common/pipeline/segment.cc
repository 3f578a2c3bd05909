#include "common/pipeline/segment.h"

#include <chrono>
#include <cmath>

#include "common/diffusion/lodge_denoisers.h"
#include "common/diffusion/sampler.h"
#include "common/motion/motion.h"
#include "common/pipeline/global_stage.h"
#include "common/pipeline/model.h"

namespace lodge::pipeline {

class SegmentWorkspace {
 public:
  SegmentWorkspace(const LodgeModel& m, int num_threads)
      : model(&m),
        threads(num_threads),
        frames(m.config().pipeline.local_window),
        net(m.local_net(), frames, num_threads),
        sampler(frames, m.config().local.nfeats, m.config().local.style_dim) {}
  const LodgeModel* model;
  int threads;
  int frames;
  diffusion::LocalDenoiser net;
  diffusion::Sampler sampler;
};

void SegmentWorkspaceDeleter::operator()(SegmentWorkspace* w) const { delete w; }

int SegmentWorkspaceThreads(const SegmentWorkspace& w) { return w.threads; }

SegmentWorkspacePtr MakeSegmentWorkspace(const LodgeModel& model, int threads) {
  return SegmentWorkspacePtr(new SegmentWorkspace(model, std::max(1, threads)));
}

Status ValidateSegmentJob(const LodgeModel& model, const SegmentJob& job) {
  const auto& cfg = model.config();
  const std::string what = "segment job " + std::to_string(job.window_index);
  if (job.frames != cfg.pipeline.local_window)
    return InvalidArgumentError(what + ": frames " + std::to_string(job.frames) +
                                " != model local window " +
                                std::to_string(cfg.pipeline.local_window));
  if (job.music_dims != cfg.local.cond_dim)
    return InvalidArgumentError(what + ": music has " + std::to_string(job.music_dims) +
                                " dims, the model expects " + std::to_string(cfg.local.cond_dim));
  if (job.music.size() != static_cast<size_t>(job.frames) * static_cast<size_t>(job.music_dims))
    return InvalidArgumentError(what + ": music has " + std::to_string(job.music.size()) +
                                " floats, expected " + std::to_string(job.frames) + "x" +
                                std::to_string(job.music_dims));
  for (size_t i = 0; i < job.music.size(); ++i)
    if (!std::isfinite(job.music[i]))
      return InvalidArgumentError(what + ": music frame " + std::to_string(i / job.music_dims) +
                                  " dim " + std::to_string(i % job.music_dims) + " is not finite");
  if (job.genre < 0 || job.genre >= cfg.local.num_genres)
    return InvalidArgumentError(what + ": genre " + std::to_string(job.genre) + " outside [0, " +
                                std::to_string(cfg.local.num_genres) + ")");
  if (job.constraint.frames != job.frames || job.constraint.channels != cfg.local.nfeats)
    return InvalidArgumentError(what + ": constraint is not " + std::to_string(job.frames) + "x" +
                                std::to_string(cfg.local.nfeats));
  LODGE_RETURN_IF_ERROR(
      diffusion::ValidateConstraint(job.constraint, (what + " constraint").c_str()));
  LODGE_RETURN_IF_ERROR(diffusion::ValidateSamplerOptions(job.sampler));
  if (job.noise.batch_size <= 0 || job.noise.batch_index < 0 ||
      job.noise.batch_index >= job.noise.batch_size)
    return InvalidArgumentError(what + ": noise batch_index " +
                                std::to_string(job.noise.batch_index) + " outside batch_size " +
                                std::to_string(job.noise.batch_size));
  return OkStatus();
}

StatusOr<SegmentResult> RunSegment(const LodgeModel& model, const SegmentJob& job,
                                   SegmentWorkspace* workspace, const StepCallback& on_step) {
  const auto start = std::chrono::steady_clock::now();
  LODGE_RETURN_IF_ERROR(ValidateSegmentJob(model, job));
  SegmentWorkspacePtr own;
  if (workspace == nullptr) {
    own = MakeSegmentWorkspace(model);
    workspace = own.get();
  }
  if (workspace->model != &model)
    return InvalidArgumentError("RunSegment: workspace belongs to another model");
  workspace->net.SetWindow(job.music.data(), job.genre);
  SegmentResult r;
  r.window_index = job.window_index;
  r.frames = job.frames;
  const int C = model.config().local.nfeats;
  r.normalized.resize(static_cast<size_t>(job.frames) * C);
  diffusion::StepObserver observer;
  if (on_step)
    observer = [&](const diffusion::StepInfo& s) { return on_step(s.step + 1, s.total); };
  Status s = workspace->sampler.Run(model.local_schedule(), workspace->net, job.sampler,
                                    &job.constraint, job.noise, r.normalized.data(), observer);
  if (!s.ok()) return s.WithContext("segment job " + std::to_string(job.window_index));
  for (float v : r.normalized)
    if (!std::isfinite(v))
      return InternalError("segment job " + std::to_string(job.window_index) +
                           ": the sampler produced a non-finite value");
  r.motion = r.normalized;
  ToOutputMotion(model.normalizer(), r.motion.data(), job.frames);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

}  // namespace lodge::pipeline
