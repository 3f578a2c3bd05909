// Segment jobs: the unit of local-stage work. The global stage turns a song into one SegmentJob
// per n-frame local window; RunSegment() samples one job with the local network and returns its
// motion; Stitch() assembles the song. `lodge generate` (a thread pool), a cluster worker and the
// tests all call these same functions, so the single-process and cluster paths are one code path.
// These structs carry no ZeroMQ/protobuf types; common/transport maps them to lodge.v1 messages.
//
// Layouts (row-major float32): music (frames, 35) raw features (music is never normalized);
// constraint.value (frames, 139) normalized; motion (frames, 139) unnormalized, official layout
// [contact 4 | root x,y,z 3 | 22 joints x 6D 132], 6D Gram-Schmidt-orthonormalized by the
// pytorch3d 0.3.0 round trip (spec §1.4 step 7).
//
// Noise: a job's draws depend only on job.noise (seed, invocation, batch_index, batch_size,
// generator) and the step, never on which thread or process runs it or in which order
// (common/random/noise.h). With generator kCtrNorm1, invocation 1, batch_index i and batch_size
// local_num, window i draws exactly what the official batched inpaint_soft_ddim call draws for
// row i.
//
// Thread safety: RunSegment() may run concurrently on one shared LodgeModel, each call with its
// own SegmentWorkspace (or none: one is then allocated for the call).
#ifndef LODGE_COMMON_PIPELINE_SEGMENT_H_
#define LODGE_COMMON_PIPELINE_SEGMENT_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "common/base/status.h"
#include "common/diffusion/constraint.h"
#include "common/diffusion/sampler_options.h"
#include "common/pipeline/plan.h"
#include "common/random/noise.h"

namespace lodge::pipeline {

class LodgeModel;        // common/pipeline/model.h: the loaded bundle + both networks (immutable)
class SegmentWorkspace;  // per-thread scratch, allocated once, reused across jobs of one model

struct SegmentJob {
  int window_index = 0;              // i: local window of the song (also the output order)
  int frames = 0;                    // n (bundle pipeline.local_window)
  int music_dims = 35;               // cond_dim
  std::vector<float> music;          // (frames, music_dims)
  diffusion::Constraint constraint;  // normalized value + compact mask (hard / soft rows x dims)
  int genre = 0;                     // [0, num_genres)
  diffusion::SamplerOptions sampler;
  random::NoiseKey noise;
};

struct SegmentResult {
  int window_index = 0;
  int frames = 0;
  std::vector<float> normalized;  // (frames, 139) what the sampler returned (normalized space)
  std::vector<float> motion;      // (frames, 139) unnormalized + 6D round trip
  double seconds = 0;             // wall time of RunSegment
};

// Called after every sampler step (network evaluation pair) with (done, total); returning false
// cancels the job (RunSegment then returns Cancelled).
using StepCallback = std::function<bool(int done, int total)>;

// InvalidArgument naming the field for a malformed job (sizes, genre, NaN music, bad mask).
Status ValidateSegmentJob(const LodgeModel& model, const SegmentJob& job);

// Samples one local window. `workspace` may be null (one is allocated for this call).
StatusOr<SegmentResult> RunSegment(const LodgeModel& model, const SegmentJob& job,
                                   SegmentWorkspace* workspace = nullptr,
                                   const StepCallback& on_step = nullptr);

// Per-thread scratch for RunSegment: network activations and sampler buffers for one window,
// allocated once by MakeSegmentWorkspace and reused for every job of that thread.
struct SegmentWorkspaceDeleter {
  void operator()(SegmentWorkspace* w) const;
};
using SegmentWorkspacePtr = std::unique_ptr<SegmentWorkspace, SegmentWorkspaceDeleter>;
// threads: the intra-op threads of the window's network passes (>= 1; the result is
// byte-identical for any value).
SegmentWorkspacePtr MakeSegmentWorkspace(const LodgeModel& model, int threads = 1);
int SegmentWorkspaceThreads(const SegmentWorkspace& workspace);

// Assembles the song motion (plan.output_frames, 139) from one result per local window (any
// order; every window exactly once). Official: plain concatenation. Improved: root x/z offsets
// accumulated so window k+1 continues from where window k ended (one-frame velocity
// extrapolation), then cropped to the song length.
StatusOr<std::vector<float>> Stitch(const SongPlan& plan,
                                    const std::vector<SegmentResult>& results);

}  // namespace lodge::pipeline

#endif  // LODGE_COMMON_PIPELINE_SEGMENT_H_
