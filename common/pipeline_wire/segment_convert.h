// lodge.v1 <-> lodge::pipeline structs: SegmentTask <-> pipeline::SegmentJob, SegmentResult
// <-> pipeline::SegmentResult, SamplerOptions, NoiseKey. Field for field, so a job crossing
// the wire samples exactly as in `lodge generate` (proto/lodge/v1/segment.proto).
//
// The constraint travels compactly: the value rows of hard_rows ∪ soft_rows, full width; every
// other value row arrives as zeros. Only masked entries of a value are read
// (common/diffusion/constraint.h), so sampling is unchanged. FromProto functions check every
// size, enum and index and return InvalidArgument naming the field.
//
// Thread safety: pure functions.
#ifndef LODGE_COMMON_PIPELINE_WIRE_SEGMENT_CONVERT_H_
#define LODGE_COMMON_PIPELINE_WIRE_SEGMENT_CONVERT_H_

#include "common/base/status.h"
#include "common/diffusion/sampler_options.h"
#include "common/pipeline/segment.h"
#include "common/random/noise.h"
#include "lodge/v1/segment.pb.h"

namespace lodge::transport {

void SamplerOptionsToProto(const diffusion::SamplerOptions& in, v1::SamplerOptions* out);
StatusOr<diffusion::SamplerOptions> SamplerOptionsFromProto(const v1::SamplerOptions& in);

void NoiseKeyToProto(const random::NoiseKey& in, v1::NoiseKey* out);
StatusOr<random::NoiseKey> NoiseKeyFromProto(const v1::NoiseKey& in);

// `nfeats`: motion channels of the result (139).
void SegmentJobToProto(const pipeline::SegmentJob& job, int nfeats, v1::SegmentTask* out);
StatusOr<pipeline::SegmentJob> SegmentJobFromProto(const v1::SegmentTask& task);

// The unnormalized motion (and the normalized sampler output) of a result.
void SegmentResultToProto(const pipeline::SegmentResult& result, int nfeats, v1::Tensor* motion,
                          v1::Tensor* normalized);
// A result for Stitch from a stored motion tensor of window `window_index`.
StatusOr<pipeline::SegmentResult> SegmentResultFromProto(const v1::Tensor& motion, int window_index,
                                                         int frames, int nfeats);

}  // namespace lodge::transport

#endif  // LODGE_COMMON_PIPELINE_WIRE_SEGMENT_CONVERT_H_
