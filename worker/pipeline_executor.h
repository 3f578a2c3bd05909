// PipelineExecutor: the product SegmentExecutor. Run() converts the task to a
// pipeline::SegmentJob (common/pipeline_wire/segment_convert.h), validates it against the model and
// calls pipeline::RunSegment, the function `lodge generate` runs per window; cancellation is
// checked after every sampler step. Workspaces (network scratch, sampler buffers) are allocated
// once per compute thread and reused for every segment it runs (a free list, at most
// `capacity` of them).
//
// `threads` (WorkerOptions.threads, `lodge-worker --threads`) is the number of intra-op threads
// of one segment's network passes (GEMM tiles and attention heads split over them; the result is
// byte-identical for any value; the same for global tasks); a worker's window parallelism is its
// capacity, so it uses capacity x threads cores.
//
// Thread safety: Run() may be called from several threads at once.
#ifndef LODGE_WORKER_PIPELINE_EXECUTOR_H_
#define LODGE_WORKER_PIPELINE_EXECUTOR_H_

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "common/pipeline/model.h"
#include "common/pipeline/numerics.h"
#include "common/pipeline/segment.h"
#include "common/pipeline/step_progress.h"
#include "worker/segment_executor.h"

namespace lodge::worker {

class PipelineExecutor final : public SegmentExecutor {
 public:
  // `progress` (may be null; must outlive the executor) counts the local sampler steps for a
  // progress display.
  explicit PipelineExecutor(std::shared_ptr<const pipeline::LodgeModel> model,
                            pipeline::StepProgress* progress = nullptr)
      : model_(std::move(model)),
        progress_(progress),
        numerics_(pipeline::LocalNumerics(model_->precision()).ToString()) {}
  static StatusOr<std::unique_ptr<PipelineExecutor>> Load(
      const std::string& bundle_path, nn::ops::Precision precision = nn::ops::Precision::kFp32);

  const std::string& model_hash() const override { return model_->bundle().model_hash(); }
  // pipeline::LocalNumerics() of this process at the model's precision, canonical.
  std::string numerics() const override { return numerics_; }
  StatusOr<v1::Tensor> Run(const v1::SegmentTask& task, int threads,
                           const std::atomic<bool>& cancelled) const override;
  // A global window: transport::GlobalWindowJobFromProto (sizes checked against this model
  // before anything is allocated), then pipeline::RunGlobalWindow on the same loaded model at
  // the same precision, `threads` intra-op threads; cancellation is checked after every step.
  bool runs_global() const override { return true; }
  StatusOr<v1::Tensor> RunGlobal(const v1::GlobalTask& task, int threads,
                                 const std::atomic<bool>& cancelled) const override;

 private:
  std::shared_ptr<const pipeline::LodgeModel> model_;
  pipeline::StepProgress* progress_;
  mutable std::mutex mu_;
  mutable std::vector<pipeline::SegmentWorkspacePtr> free_;  // guarded by mu_
  std::string numerics_;
};

}  // namespace lodge::worker

#endif  // LODGE_WORKER_PIPELINE_EXECUTOR_H_
