#include "worker/pipeline_executor.h"

#include <algorithm>
#include <cstddef>

#include "common/pipeline/global_stage.h"
#include "common/pipeline_wire/global_convert.h"
#include "common/pipeline_wire/segment_convert.h"
#include "common/transport/tensor_convert.h"

namespace lodge::worker {

StatusOr<std::unique_ptr<PipelineExecutor>> PipelineExecutor::Load(const std::string& bundle_path,
                                                                   nn::ops::Precision precision) {
  LODGE_ASSIGN_OR_RETURN(std::shared_ptr<const pipeline::LodgeModel> model,
                         pipeline::LodgeModel::Load(bundle_path, precision));
  return std::make_unique<PipelineExecutor>(std::move(model));
}

StatusOr<v1::Tensor> PipelineExecutor::Run(const v1::SegmentTask& task, int threads,
                                           const std::atomic<bool>& cancelled) const {
  LODGE_ASSIGN_OR_RETURN(pipeline::SegmentJob job, transport::SegmentJobFromProto(task));
  LODGE_RETURN_IF_ERROR(pipeline::ValidateSegmentJob(*model_, job));
  pipeline::SegmentWorkspacePtr ws;
  {
    std::lock_guard<std::mutex> lock(mu_);
    threads = std::max(1, threads);
    for (size_t i = 0; i < free_.size(); ++i) {
      if (pipeline::SegmentWorkspaceThreads(*free_[i]) == threads) {
        ws = std::move(free_[i]);
        free_.erase(free_.begin() + static_cast<std::ptrdiff_t>(i));
        break;
      }
    }
  }
  if (!ws) ws = pipeline::MakeSegmentWorkspace(*model_, threads);
  auto result = pipeline::RunSegment(*model_, job, ws.get(), [&](int, int) {
    if (progress_ != nullptr) progress_->local_steps.fetch_add(1, std::memory_order_relaxed);
    return !cancelled.load();
  });
  {
    std::lock_guard<std::mutex> lock(mu_);
    free_.push_back(std::move(ws));
  }
  if (!result.ok()) return result.status();
  v1::Tensor motion;
  transport::SegmentResultToProto(*result, task.nfeats(), &motion, nullptr);
  return motion;
}

StatusOr<v1::Tensor> PipelineExecutor::RunGlobal(const v1::GlobalTask& task, int threads,
                                                 const std::atomic<bool>& cancelled) const {
  const auto& cfg = model_->config();
  const transport::GlobalTaskLimits limits{cfg.global.seq_len, cfg.global.cond_dim,
                                           cfg.pipeline.global_sample_len, cfg.global.nfeats};
  LODGE_ASSIGN_OR_RETURN(pipeline::GlobalWindowJob job,
                         transport::GlobalWindowJobFromProto(task, limits));
  LODGE_ASSIGN_OR_RETURN(
      std::vector<float> motion,
      pipeline::RunGlobalWindow(*model_, job, threads, [&](const diffusion::StepInfo&) {
        if (progress_ != nullptr) progress_->global_steps.fetch_add(1, std::memory_order_relaxed);
        return !cancelled.load();
      }));
  v1::Tensor out;
  transport::TensorToProto(motion.data(), {limits.rows, limits.nfeats}, &out);
  return out;
}

}  // namespace lodge::worker
