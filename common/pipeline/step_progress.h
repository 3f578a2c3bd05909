// StepProgress: sampler steps finished in this process, for a live progress display (`lodge
// generate` shows steps and a step-rate ETA next to the windows). The global stage
// (coordinator::PipelineBackend, one count per DDIM step of any global window) and every local
// window (worker::PipelineExecutor, one per sampler step) add to it from their threads; the
// display reads it. Totals are the caller's to know (plan.global_num x global steps,
// plan.local_num x local steps). A retried window counts its steps again.
//
// Thread safety: lock-free counters, any thread.
#ifndef LODGE_COMMON_PIPELINE_STEP_PROGRESS_H_
#define LODGE_COMMON_PIPELINE_STEP_PROGRESS_H_

#include <atomic>
#include <cstdint>

namespace lodge::pipeline {

struct StepProgress {
  std::atomic<int64_t> global_steps{0};
  std::atomic<int64_t> local_steps{0};
};

}  // namespace lodge::pipeline

#endif  // LODGE_COMMON_PIPELINE_STEP_PROGRESS_H_
