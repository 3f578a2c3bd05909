#include "common/pipeline_wire/keyframe_convert.h"

#include <cmath>
#include <string>

namespace lodge::transport {
namespace {

constexpr int kPoseChannels = 139;  // docs/architecture.md: motion rows are (139,)

}  // namespace

void KeyframeToProto(const pipeline::Keyframe& in, v1::Keyframe* out) {
  out->set_frame(in.frame);
  out->mutable_pose()->Assign(in.pose.begin(), in.pose.end());
  out->set_source(in.source);
}

StatusOr<std::vector<pipeline::Keyframe>> KeyframesFromProto(
    const google::protobuf::RepeatedPtrField<v1::Keyframe>& in) {
  std::vector<pipeline::Keyframe> out;
  out.reserve(static_cast<size_t>(in.size()));
  for (int i = 0; i < in.size(); ++i) {
    const v1::Keyframe& k = in.Get(i);
    const std::string name =
        "job keyframe #" + std::to_string(i) + (k.source().empty() ? "" : " (" + k.source() + ")");
    if (k.frame() < 0)
      return InvalidArgumentError(name + ": frame " + std::to_string(k.frame()) + " is negative");
    if (k.pose_size() != kPoseChannels) {
      return InvalidArgumentError(name + ": pose has " + std::to_string(k.pose_size()) +
                                  " values, expected " + std::to_string(kPoseChannels));
    }
    pipeline::Keyframe kf;
    kf.frame = k.frame();
    kf.pose.assign(k.pose().begin(), k.pose().end());
    for (int c = 0; c < kPoseChannels; ++c) {
      if (!std::isfinite(kf.pose[static_cast<size_t>(c)])) {
        return InvalidArgumentError(name + ": pose value " + std::to_string(c) + " is not finite");
      }
    }
    kf.source = k.source().empty() ? name : k.source();
    out.push_back(std::move(kf));
  }
  return out;
}

}  // namespace lodge::transport
