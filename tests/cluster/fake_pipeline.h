// Test seam: a deterministic fake of the pipeline stages the cluster runs (NOT the product;
// the product backend and executor call lodge::pipeline). FakeBackend plans a song of T
// feature frames (T, 35) into T / 256 windows, each with a constraint of hard and soft rows;
// FakeExecutor computes each window as a fixed function of everything the task carries (music,
// constraint values and mask, genre, seed, window index), so any loss or corruption of a field
// in transit changes the output; FakeReference is the single-process run of the same stages,
// the analogue of `lodge generate`.
//
// Hooks for fault tests: on_start is called when a segment starts (the test executables print
// "STARTED <job> <window> <attempt>" on stdout from it); block_window makes the executor wait
// for cancellation on that window (a worker "mid-segment"); fail_window makes it fail (retryable).
//
// Thread safety: immutable after construction, except that hooks run on compute threads and
// FakeExecutor::block_window may change at any time.
#ifndef LODGE_TESTS_CLUSTER_FAKE_PIPELINE_H_
#define LODGE_TESTS_CLUSTER_FAKE_PIPELINE_H_

#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include "coordinator/job_backend.h"
#include "worker/segment_executor.h"

namespace lodge::testing {

inline constexpr int kFakeFrames = 256;
inline constexpr int kFakeMusicDims = 35;
inline constexpr int kFakeNfeats = 139;
// The fake global stage (`--global-stage workers`): one global window per 1024 frames (the
// last one padded by wrapping), each a (kFakeGlobalRows, 139) motion that shifts the constraint
// values of the segments it covers (4 per global window).
inline constexpr int kFakeGlobalFrames = 1024;
inline constexpr int kFakeGlobalRows = 8;

class FakeBackend : public coordinator::JobBackend {
 public:
  explicit FakeBackend(std::string model_hash) : hash_(std::move(model_hash)) {}
  const std::string& model_hash() const override { return hash_; }
  StatusOr<coordinator::PlannedJob> Plan(const v1::JobSpec& spec) const override;
  // Reports kFakePlanSteps in all, half of them done before Plan() (so a test blocking in
  // on_plan sees 5/10), all after.
  StatusOr<coordinator::PlannedJob> PlanWithProgress(
      const v1::JobSpec& spec, coordinator::PlanProgress* progress) const override;
  static constexpr int64_t kFakePlanSteps = 10;
  StatusOr<std::vector<uint8_t>> Stitch(const std::string& plan,
                                        const std::vector<v1::Tensor>& windows) const override;
  // Calls on_write_outputs (if set; runs on the coordinator's background pool) and succeeds.
  Status WriteOutputs(const coordinator::FinishRequest& request,
                      const std::vector<uint8_t>& motion_npy) const override;
  std::string numerics() const override { return "isa=fake;precision=fp32;libs=coordinator"; }
  StatusOr<std::vector<v1::GlobalTask>> PlanGlobal(const v1::JobSpec& spec) const override;
  // Plan()'s tasks with every segment's constraint values shifted by its global motion.
  StatusOr<coordinator::PlannedJob> PlanFromGlobal(
      const v1::JobSpec& spec, const std::vector<v1::Tensor>& global_motions) const override;

  std::function<void()> on_write_outputs;  // set before the coordinator starts
  // The next this-many WriteOutputs calls fail (RESOURCE_EXHAUSTED: a full disk).
  mutable std::atomic<int> fail_write_outputs{0};
  // Called first in Plan (on the coordinator's background pool): may block, throw or kill.
  std::function<void(const v1::JobSpec&)> on_plan;

 private:
  StatusOr<coordinator::PlannedJob> PlanSegments(
      const v1::JobSpec& spec, const std::vector<std::vector<float>>* global) const;
  std::string hash_;
};

class FakeExecutor : public worker::SegmentExecutor {
 public:
  explicit FakeExecutor(std::string model_hash) : hash_(std::move(model_hash)) {}
  const std::string& model_hash() const override { return hash_; }
  std::string numerics() const override { return numerics_value; }
  StatusOr<v1::Tensor> Run(const v1::SegmentTask& task, int threads,
                           const std::atomic<bool>& cancelled) const override;

  std::function<void(const v1::SegmentTask&)> on_start;
  // Called when a blocked window returns because it was cancelled.
  std::function<void(const v1::SegmentTask&)> on_cancelled;
  // Atomic: a test may change it while compute threads run (TSan found the race).
  std::atomic<int> block_window{-1};
  bool block_first_attempt_only = false;  // block_window blocks attempt 1 only
  int fail_window = -1;
  std::string numerics_value = "isa=fake;precision=fp32;libs=worker";  // "" = an old worker
  // Global tasks: a fixed function of the task; on_global_start / block_global_window as the
  // segment hooks (block_first_attempt_only applies too). runs_global = false: an old worker.
  bool runs_global() const override { return runs_global_value; }
  StatusOr<v1::Tensor> RunGlobal(const v1::GlobalTask& task, int threads,
                                 const std::atomic<bool>& cancelled) const override;
  std::function<void(const v1::GlobalTask&)> on_global_start;
  int block_global_window = -1;
  bool runs_global_value = true;

 private:
  std::string hash_;
};

// The song features (T, 35) as .npy bytes, a deterministic function of `seed`.
std::vector<uint8_t> FakeFeaturesNpy(int frames, uint32_t seed);
v1::JobSpec FakeSpec(const std::string& song, int frames, uint64_t seed);
// Plan + Run every window in order + Stitch, in this process.
StatusOr<std::vector<uint8_t>> FakeReference(const v1::JobSpec& spec, const std::string& hash);
// The same with the global stage: PlanGlobal + RunGlobal every window + PlanFromGlobal + Run +
// Stitch, in this process (what a `--global-stage workers` cluster must return).
StatusOr<std::vector<uint8_t>> FakeGlobalReference(const v1::JobSpec& spec,
                                                   const std::string& hash);

// The worker's answer to `task`: the executor's motion under the task's job, window and
// attempt (a scheduler test's stand-in for a worker's SegmentResult). Fails the test if the
// executor refuses the task.
v1::SegmentResult ComputeResult(const FakeExecutor& executor, const v1::SegmentTask& task);

}  // namespace lodge::testing

#endif  // LODGE_TESTS_CLUSTER_FAKE_PIPELINE_H_
