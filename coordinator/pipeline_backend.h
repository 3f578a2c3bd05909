// PipelineBackend: the product JobBackend. Plan() runs exactly the stages `lodge generate`
// runs before the local stage (pipeline::PlanSong, PlanMusic, RunGlobalStage,
// BuildSegmentJobs with the same GenerateOptions) and converts each SegmentJob to a
// lodge.v1.SegmentTask; Stitch() is pipeline::Stitch on the returned windows, serialized as the
// same .npy `lodge generate` writes. The plan is made once, in Plan(), and carried: the
// persisted plan is {"song_frames", "mode", "output_frames", "local_windows", "global_windows",
// "flag"} (JSON), which is all Stitch() (pipeline::Stitch reads mode, layout.local_window,
// local_num and output_frames) and the job record need, so stitching after a restart needs no
// global stage and no PlanSong (a plan stored with only song_frames and mode is planned again).
//
// User keyframes travel in JobSpec.keyframes (resolved on the client, keyframe_convert.h) and
// enter BuildSegmentJobs exactly as in `lodge generate --keyframes`.
//
// Thread safety: immutable; Plan(), Stitch() and WriteOutputs() may run on several background
// threads at once.
// WriteOutputs() runs on the coordinator's server thread (ffmpeg for a video blocks it).
#ifndef LODGE_COORDINATOR_PIPELINE_BACKEND_H_
#define LODGE_COORDINATOR_PIPELINE_BACKEND_H_

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/pipeline/generate.h"
#include "common/pipeline/job_record.h"
#include "common/pipeline/model.h"
#include "common/pipeline/numerics.h"
#include "common/pipeline/step_progress.h"
#include "coordinator/job_backend.h"

namespace lodge::coordinator {

// The GenerateOptions a JobSpec means (what `lodge generate` with the same flags uses):
// transport::GenerateOptionsFromJobSpec with the model's genre count.
StatusOr<pipeline::GenerateOptions> GenerateOptionsFromSpec(const v1::JobSpec& spec,
                                                            const pipeline::LodgeModel& model);

class PipelineBackend final : public JobBackend {
 public:
  // `threads`: threads of the global stage per song (0: all cores). `progress` (may be null;
  // must outlive the backend) counts the global stage's steps for a progress display.
  // `planned` (optional): the plan of the song this backend is made for, carried from the
  // caller (`lodge generate` plans before the cluster starts: it splits its threads by the
  // window count); a spec with its song_frames and mode uses it instead of planning again.
  PipelineBackend(std::shared_ptr<const pipeline::LodgeModel> model, int threads,
                  pipeline::StepProgress* progress = nullptr,
                  std::optional<pipeline::SongPlan> planned = std::nullopt)
      : model_(std::move(model)),
        threads_(threads),
        progress_(progress),
        planned_(std::move(planned)) {}
  static StatusOr<std::unique_ptr<PipelineBackend>> Load(const std::string& bundle_path,
                                                         int threads);

  const std::string& model_hash() const override { return model_->bundle().model_hash(); }
  StatusOr<PlannedJob> Plan(const v1::JobSpec& spec) const override;
  // Counts the global stage's steps into `progress` (steps_total once the song is planned).
  StatusOr<PlannedJob> PlanWithProgress(const v1::JobSpec& spec,
                                        PlanProgress* progress) const override;
  // The options as GenerateOptionsFromSpec reads them, and inline features as
  // transport::CheckJobSpecFeatures checks them (job_spec_check.h) with the model's config.
  Status ValidateSpec(const v1::JobSpec& spec) const override;
  StatusOr<std::vector<uint8_t>> Stitch(const std::string& plan,
                                        const std::vector<v1::Tensor>& windows) const override;
  // <dir>/<stem>.json (the job record RecordOf(request) with the spec's outputs) and the
  // spec's exports / video via motion::WriteJobOutputs; the skeleton is the bundle's
  // skeleton.rest_joints if it has one, else motion::DefaultSkeleton().
  Status WriteOutputs(const FinishRequest& request,
                      const std::vector<uint8_t>& motion_npy) const override;
  // The job record of a finished job (docs/job-record.md) without "outputs": options from
  // the spec, the plan's sizes from the persisted plan, numerics {numerics(), the windows'},
  // run {"lodge-coordinator", job id, shared features path, model path, threads}.
  StatusOr<pipeline::JobRecord> RecordOf(const FinishRequest& request) const;
  // pipeline::LocalNumerics() of this process, canonical.
  std::string numerics() const override { return numerics_; }
  // `--global-stage workers`: the same plan and options as Plan(), one GlobalTask per global
  // window (pipeline::BuildGlobalWindowJobs), and from the windows' motions
  // (pipeline::GlobalStageFromWindows) the very segment tasks Plan() returns.
  StatusOr<std::vector<v1::GlobalTask>> PlanGlobal(const v1::JobSpec& spec) const override;
  StatusOr<PlannedJob> PlanFromGlobal(const v1::JobSpec& spec,
                                      const std::vector<v1::Tensor>& global_motions) const override;

 private:
  // The SongPlan Stitch() needs, from the persisted plan.
  StatusOr<pipeline::SongPlan> StitchPlanOf(const std::string& plan_text,
                                            pipeline::CompatMode mode) const;
  // A spec's options, features, plan and plan music (what every Plan* starts with).
  struct PreparedSong {
    pipeline::GenerateOptions options;
    int64_t frames = 0;
    pipeline::SongPlan plan;
    std::vector<float> music;
    pipeline::GlobalStageOptions global;
  };
  StatusOr<PreparedSong> Prepare(const v1::JobSpec& spec) const;
  StatusOr<PlannedJob> SegmentTasks(const PreparedSong& song,
                                    const pipeline::GlobalStageResult& global) const;

  std::shared_ptr<const pipeline::LodgeModel> model_;
  std::string model_path_;  // set by Load(); "" otherwise
  int threads_;
  pipeline::StepProgress* progress_;
  std::optional<pipeline::SongPlan> planned_;
  // At the model's precision.
  std::string numerics_ = pipeline::LocalNumerics(model_->precision()).ToString();
};

}  // namespace lodge::coordinator

#endif  // LODGE_COORDINATOR_PIPELINE_BACKEND_H_
