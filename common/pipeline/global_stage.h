// The global stage (spec §1.4 steps 2-4, §1.5): one global DDIM sample of global_sample_len
// (104) frames per global window of N music frames, then unnormalize and the 6D round trip
// (the official `global_*.npy` files), and the map from global rows to each local window's 24
// key rows (previous-window C0 overwrite and the last-window case included).
//
// Noise: window g is row g of the official batched ddim_sample call (invocation 0 of the run,
// batch_size global_num). Options: constant guidance w = 2 (ddim_sample uses
// self.guidance_weight), no constraint, no style noise.
//
// Thread safety: RunGlobalStage is re-entrant; the model is shared, scratch is per call.
#ifndef LODGE_COMMON_PIPELINE_GLOBAL_STAGE_H_
#define LODGE_COMMON_PIPELINE_GLOBAL_STAGE_H_

#include <functional>
#include <vector>

#include "common/base/status.h"
#include "common/diffusion/sampler.h"
#include "common/pipeline/model.h"
#include "common/pipeline/plan.h"
#include "common/random/noise.h"

namespace lodge::pipeline {

// The official invocation numbers of one song's run (infer_lodge.py: global first, then local).
inline constexpr uint64_t kGlobalInvocation = 0;
inline constexpr uint64_t kLocalInvocation = 1;

// The global sampler options the official code uses (DDIM 50, eta 1, constant w = 2).
diffusion::SamplerOptions GlobalSamplerOptions();

struct GlobalStageOptions {
  diffusion::SamplerOptions sampler = GlobalSamplerOptions();
  uint64_t seed = 0;
  random::NoiseGenerator generator = random::NoiseGenerator::kPhilox;
  int threads = 0;  // 0: all cores
  // Called after each window's sample with the number of windows done; may be null.
  std::function<void(int done, int total)> on_window;
  // Receives every step of window g (tests; progress counting); may be null. Returning false
  // cancels the stage (Cancelled).
  std::function<bool(int g, const diffusion::StepInfo&)> observer;
};

struct GlobalStageResult {
  int windows = 0;
  int rows = 0;                   // global_sample_len
  std::vector<float> normalized;  // (windows, rows, 139) the sampler outputs
  std::vector<float> motion;      // (windows, rows, 139) unnormalized + 6D round trip
};

// music: the plan's music array (PlanMusic), rows >= every window's music_begin + N.
StatusOr<GlobalStageResult> RunGlobalStage(const LodgeModel& model, const SongPlan& plan,
                                           const std::vector<float>& music,
                                           const GlobalStageOptions& options);

// One global window as a unit of work: what a cluster worker's lodge.v1.GlobalTask carries
// (common/pipeline_wire/global_convert.h; `lodge-coordinator --global-stage workers`).
// RunGlobalWindow(job g) gives exactly row g of RunGlobalStage's `motion`, bytes included: the
// same sampler, options and noise key (invocation 0, batch_index g, batch_size global_num).
struct GlobalWindowJob {
  int window_index = 0;      // g
  int frames = 0;            // N (global_window)
  int music_dims = 35;       // cond_dim
  std::vector<float> music;  // (frames, music_dims) raw features: the plan music from music_begin
  diffusion::SamplerOptions sampler = GlobalSamplerOptions();
  random::NoiseKey noise;
};

// One job per global window of the plan, in window order (options: sampler, seed, generator).
StatusOr<std::vector<GlobalWindowJob>> BuildGlobalWindowJobs(const LodgeModel& model,
                                                             const SongPlan& plan,
                                                             const std::vector<float>& music,
                                                             const GlobalStageOptions& options);
// InvalidArgument naming the field for sizes other than the model's (frames = seq_len N,
// music_dims = cond_dim, music = frames x music_dims), a non-DDIM sampler, non-finite music.
Status ValidateGlobalWindowJob(const LodgeModel& model, const GlobalWindowJob& job);
// Samples one global window with `threads` intra-op threads (byte-identical for any value):
// (global_sample_len, 139) unnormalized + 6D round trip. `observer` (may be null) sees every
// step; returning false cancels (Cancelled).
StatusOr<std::vector<float>> RunGlobalWindow(const LodgeModel& model, const GlobalWindowJob& job,
                                             int threads,
                                             const diffusion::StepObserver& observer = nullptr);
// The stage result KeyMotions reads, from one (rows, 139) motion per window (window order);
// `normalized` stays empty. InvalidArgument for a count or size other than the plan's.
StatusOr<GlobalStageResult> GlobalStageFromWindows(const SongPlan& plan,
                                                   std::vector<std::vector<float>> motions);

// The 24 (3 * primitive_len) unnormalized key rows of local window `window`, copied from the
// global motion: rows 3Pk + P/2 + m of window g's sample, except that the first local window
// of every g > 0 takes the rows falling in chunk 3k from the previous window's last chunk
// (infer_lodge.py `modata_13_temp[:8] = modata13_cat[-1][-8:]`).
std::vector<float> KeyMotions(const SongPlan& plan, const GlobalStageResult& global, int window);

// Unnormalize + 6D round trip of (rows, 139) in place (diffusion.py render_sample).
void ToOutputMotion(const Normalizer& normalizer, float* rows, int64_t n);

}  // namespace lodge::pipeline

#endif  // LODGE_COMMON_PIPELINE_GLOBAL_STAGE_H_
