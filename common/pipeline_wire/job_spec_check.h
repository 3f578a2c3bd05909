// CheckJobSpecFeatures: the checks `lodge generate` makes on its inputs before the global
// stage, applied to a submitted job before it is queued -- by `lodge submit` on the client
// (defaults of the released bundles) and again by the coordinator at submit time (its model's
// config) -- so an invalid job is refused with the reason instead of failing later. Checked:
// the .npy parses; dtype float32/float64; shape (T, cond_dim); every value finite; the song is
// long enough for the compat mode (pipeline::PlanSong: e.g. official needs >= 1024 frames);
// every keyframe inside the song (pipeline::ValidateKeyframes). Errors are INVALID_ARGUMENT or
// FAILED_PRECONDITION and name `what` (the file or the song).
//
// Thread safety: a pure function; any thread.
#ifndef LODGE_COMMON_PIPELINE_WIRE_JOB_SPEC_CHECK_H_
#define LODGE_COMMON_PIPELINE_WIRE_JOB_SPEC_CHECK_H_

#include <cstdint>
#include <string>

#include "common/base/status.h"
#include "common/bundle/bundle.h"
#include "lodge/v1/client.pb.h"

namespace lodge::transport {

// The features are `npy` (the bytes of spec.features_npy, or of the file at features_path);
// the compat mode and keyframes come from `spec`.
Status CheckJobSpecFeatures(const v1::JobSpec& spec, const std::string& npy,
                            const bundle::PipelineConfig& layout, int cond_dim,
                            const std::string& what);

}  // namespace lodge::transport

#endif  // LODGE_COMMON_PIPELINE_WIRE_JOB_SPEC_CHECK_H_
