// The whole song, in one process: plan -> global stage -> key motions -> constraints (+ user
// keyframes) -> one SegmentJob per local window -> RunSegment on a thread pool -> Stitch. The
// cluster runs the same stages (BuildSegmentJobs on the coordinator, RunSegment in workers,
// Stitch on the coordinator). Differences between the modes: plan.h and README "Compatibility
// modes". `lodge generate` runs the cluster code in-process (local_cluster::RunInProcess);
// Generate is the single-function reference it is tested against (tests/cluster, tests/pipeline)
// and the library entry point for embedders that do not want ZeroMQ.
//
// Determinism: every window's noise is keyed by (seed, invocation, window, batch size,
// generator), so the output is byte-identical for any thread count and any execution order.
//
// Thread safety: Generate is re-entrant; it uses options.threads worker threads.
#ifndef LODGE_COMMON_PIPELINE_GENERATE_H_
#define LODGE_COMMON_PIPELINE_GENERATE_H_

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/diffusion/sampler_options.h"
#include "common/pipeline/global_stage.h"
#include "common/pipeline/keyframes.h"
#include "common/pipeline/model.h"
#include "common/pipeline/plan.h"
#include "common/pipeline/segment.h"

namespace lodge::pipeline {

struct Progress {
  const char* stage = "";  // "global" | "local"
  int windows_done = 0;
  int windows_total = 0;
  int64_t steps_done = 0;  // network evaluation pairs done in this stage
  int64_t steps_total = 0;
};

struct GenerateOptions {
  CompatMode mode = CompatMode::kImproved;  // README "Compatibility modes"
  uint64_t seed = 0;
  random::NoiseGenerator generator = random::NoiseGenerator::kPhilox;
  int genre = 0;  // Genres_fd id (genre.h); official runs look it up per song
  // Local stage sampler (defaults: DDIM 50, eta 1, ramp to w = 2, soft 1.0; sampler_options.h).
  diffusion::SamplerOptions local_sampler;
  // Global stage sampler (defaults: DDIM 50, eta 1, constant w = 2; GlobalSamplerOptions()).
  diffusion::SamplerOptions global_sampler = GlobalSamplerOptions();
  int threads = 0;  // 0: all cores
  std::vector<Keyframe> keyframes;
  std::function<void(const Progress&)> on_progress;  // from worker threads, serialized
};

struct GenerateResult {
  SongPlan plan;
  GlobalStageResult global;
  std::vector<std::vector<float>> key_motions;  // per local window, 24x139 unnormalized
  std::vector<SegmentJob> jobs;
  std::vector<SegmentResult> segments;  // in window order
  std::vector<float> motion;            // (plan.output_frames, 139)
  double global_seconds = 0, local_seconds = 0;
};

// InvalidArgument naming the features for a wrong width, too few rows or a non-finite value.
Status ValidateFeatures(const float* features, int64_t frames, int dims, int expected_dims);

// The local sampler options of a mode: official = the defaults; improved = the defaults too
// (kept separate so a mode can diverge).
diffusion::SamplerOptions DefaultLocalSamplerOptions();

// Jobs for every local window (constraints from the global stage + keyframes, music per the
// plan, noise key invocation 1 / batch local_num). key_motions, if not null, receives the
// unnormalized 24 key rows of every window.
StatusOr<std::vector<SegmentJob>> BuildSegmentJobs(const LodgeModel& model, const SongPlan& plan,
                                                   const std::vector<float>& music,
                                                   const GlobalStageResult& global,
                                                   const GenerateOptions& options,
                                                   std::vector<std::vector<float>>* key_motions);

// Runs the jobs on `threads` threads (one workspace per thread); results in job order.
StatusOr<std::vector<SegmentResult>> RunSegments(
    const LodgeModel& model, const std::vector<SegmentJob>& jobs, int threads,
    const std::function<void(const Progress&)>& on_progress);

// features: (frames, dims) row-major raw music features.
StatusOr<GenerateResult> Generate(const LodgeModel& model, const float* features, int64_t frames,
                                  int dims, const GenerateOptions& options);

}  // namespace lodge::pipeline

#endif  // LODGE_COMMON_PIPELINE_GENERATE_H_
