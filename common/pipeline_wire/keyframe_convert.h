// lodge.v1.Keyframe <-> pipeline::Keyframe: the user keyframes of a JobSpec (`lodge submit
// --keyframes K.json`). The client resolves the JSON file (pipeline::LoadKeyframes: "time" ->
// frame, "rest", "file.npy:row"), so only (frame, 139 pose values, source) cross the wire and
// the coordinator reads no file of the client. The frame range is checked later against the
// song's plan (pipeline::ValidateKeyframes, in BuildSegmentJobs), as `lodge generate` does.
//
// Thread safety: pure functions.
#ifndef LODGE_COMMON_PIPELINE_WIRE_KEYFRAME_CONVERT_H_
#define LODGE_COMMON_PIPELINE_WIRE_KEYFRAME_CONVERT_H_

#include <vector>

#include "common/base/status.h"
#include "common/pipeline/keyframes.h"
#include "lodge/v1/client.pb.h"

namespace lodge::transport {

void KeyframeToProto(const pipeline::Keyframe& in, v1::Keyframe* out);

// InvalidArgument naming the keyframe (index and source) for a negative frame, a pose that is
// not 139 values, or a non-finite value.
StatusOr<std::vector<pipeline::Keyframe>> KeyframesFromProto(
    const google::protobuf::RepeatedPtrField<v1::Keyframe>& in);

}  // namespace lodge::transport

#endif  // LODGE_COMMON_PIPELINE_WIRE_KEYFRAME_CONVERT_H_
