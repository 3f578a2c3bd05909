// lodge.v1.JobSpec <-> pipeline::GenerateOptions: the one mapping between what a job asks for
// on the wire and the options the pipeline runs with. `lodge generate` and `lodge submit` fill
// a JobSpec with GenerateOptionsToJobSpec from the options their shared flags resolve to
// (cli/sampling_flags.h); the coordinator's backend reads them back with
// GenerateOptionsFromJobSpec, so one flag set means one job on both paths.
//
// Fields mapped: mode <-> compat (CompatModeName), generator <-> noise (the enums share
// values), seed, genre, local_sampler <-> sampler (full SamplerOptions), global_sampler.steps
// <-> global_steps (always written; 0 on the wire = GlobalSamplerOptions() steps), keyframes.
// Not mapped: threads and on_progress (how a process runs, not what the job is), and the
// JobSpec's song, features and outputs (exports, video, audio_path).
//
// Thread safety: pure functions.
#ifndef LODGE_COMMON_TRANSPORT_JOB_SPEC_CONVERT_H_
#define LODGE_COMMON_TRANSPORT_JOB_SPEC_CONVERT_H_

#include "common/base/status.h"
#include "common/pipeline/generate.h"
#include "lodge/v1/client.pb.h"

namespace lodge::transport {

// Sets the fields listed above on `spec` (the others are left as they are).
void GenerateOptionsToJobSpec(const pipeline::GenerateOptions& options, v1::JobSpec* spec);

// The options `spec` means. InvalidArgument naming the field for an unknown compat or noise
// value, a genre outside [0, num_genres), bad sampler options, negative global steps or a
// malformed keyframe.
StatusOr<pipeline::GenerateOptions> GenerateOptionsFromJobSpec(const v1::JobSpec& spec,
                                                               int num_genres);

}  // namespace lodge::transport

#endif  // LODGE_COMMON_TRANSPORT_JOB_SPEC_CONVERT_H_
