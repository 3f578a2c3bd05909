// JobBackend: what the coordinator needs from the pipeline, as a seam. The product backend
// (pipeline_backend.h) runs lodge::pipeline's global stage and stitching, the same stages
// `lodge generate` runs; tests use a deterministic fake.
//
//   Plan(spec)      the global stage (PlanWithProgress: the same, counting its steps): the
//                   song's features -> one SegmentTask per local window (job_id/attempt left
//                   empty; the coordinator fills them) plus an
//                   opaque `plan` the store persists so Stitch works after a restart without
//                   re-running the global stage.
//   Stitch(plan, w) the window results, in window order -> the song's (T, 139) .npy bytes.
//   WriteOutputs    after the .npy is written to <dir>/<stem>.npy: the job's other files
//                   (JobSpec exports/video + the job record <stem>.json, docs/job-record.md,
//                   with the request's plan and the numerics of the windows' workers and the
//                   backend's own). Default: nothing.
//   ValidateSpec    at submit, on the server thread, before the job is queued: what can be
//                   checked cheaply without the global stage (options; inline features'
//                   dtype, shape, values, length; keyframes). Default: nothing.
//   PlanGlobal(spec)      `--global-stage workers`: the song's features -> one GlobalTask per
//                   global window (job_id/attempt left empty), nothing sampled here.
//   PlanFromGlobal(spec, g) the global windows' results (GlobalResult.motion, window order)
//                   -> what Plan() returns for the same spec, byte for byte.
//   Defaults of both: UNIMPLEMENTED (a backend that only runs the global stage itself).
//   numerics()      the canonical numerics fingerprint of the backend's process (the global
//                   stage runs here; common/pipeline/numerics.h). Default: "" (unknown).
//
// Thread safety: implementations are immutable after construction; Plan() is called from the
// coordinator's background pool (several threads at once), and so are Stitch() and
// WriteOutputs() (finish_job.h).
#ifndef LODGE_COORDINATOR_JOB_BACKEND_H_
#define LODGE_COORDINATOR_JOB_BACKEND_H_

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "common/base/status.h"
#include "lodge/v1/client.pb.h"
#include "lodge/v1/global.pb.h"
#include "lodge/v1/segment.pb.h"

namespace lodge::coordinator {

struct PlannedJob {
  std::string plan;                    // opaque, persisted with the job
  std::vector<v1::SegmentTask> tasks;  // one per window, window_index = position
};

// The global stage's progress, written by the planning thread and read by the server thread
// (JobInfo.global_steps_done/total): sampler steps over all the song's global windows.
struct PlanProgress {
  std::atomic<int64_t> steps_done{0};
  std::atomic<int64_t> steps_total{0};
};

// A job whose windows are all done, to be written (finish_job.h).
struct FinishRequest {
  std::string job_id;
  std::string plan;                 // the plan the job store holds for the job
  std::vector<v1::Tensor> windows;  // the window results, in window order
  v1::JobSpec spec;
  std::string dir;                           // <output_dir>/<job_id>
  std::string stem;                          // file stem from the song name
  std::vector<std::string> window_numerics;  // of the workers that computed the windows
};

class JobBackend {
 public:
  virtual ~JobBackend() = default;
  // Bundle::model_hash() of the coordinator's model; only workers reporting it get segments.
  virtual const std::string& model_hash() const = 0;
  virtual StatusOr<PlannedJob> Plan(const v1::JobSpec& spec) const = 0;
  // Plan(spec), counting its steps into `progress` (may be null). Default: Plan(spec), no counts.
  virtual StatusOr<PlannedJob> PlanWithProgress(const v1::JobSpec& spec,
                                                PlanProgress* progress) const {
    (void)progress;
    return Plan(spec);
  }
  virtual StatusOr<std::vector<uint8_t>> Stitch(const std::string& plan,
                                                const std::vector<v1::Tensor>& windows) const = 0;
  virtual Status ValidateSpec(const v1::JobSpec& spec) const {
    (void)spec;
    return OkStatus();
  }
  // `request.windows` may already be released; `motion_npy` is Stitch()'s result.
  virtual Status WriteOutputs(const FinishRequest& request,
                              const std::vector<uint8_t>& motion_npy) const {
    (void)request, (void)motion_npy;
    return OkStatus();
  }
  virtual std::string numerics() const { return {}; }
  virtual StatusOr<std::vector<v1::GlobalTask>> PlanGlobal(const v1::JobSpec& spec) const {
    (void)spec;
    return UnimplementedError("this coordinator backend runs the global stage itself");
  }
  virtual StatusOr<PlannedJob> PlanFromGlobal(const v1::JobSpec& spec,
                                              const std::vector<v1::Tensor>& global_motions) const {
    (void)spec, (void)global_motions;
    return UnimplementedError("this coordinator backend runs the global stage itself");
  }
};

}  // namespace lodge::coordinator

#endif  // LODGE_COORDINATOR_JOB_BACKEND_H_
