#include "common/eval/joints.h"

#include <algorithm>
#include <cmath>

#include "common/base/check.h"
#include "common/motion/fk.h"

namespace lodge::eval {

Status ValidateJoints(const Joints& joints, const std::string& what) {
  if (joints.frames <= 0 || joints.joints <= 0)
    return InvalidArgumentError(what + ": no frames or no joints");
  if (joints.xyz.size() != static_cast<size_t>(joints.frames * joints.joints * 3))
    return InvalidArgumentError(what + ": joint array size does not match its shape");
  for (int64_t t = 0; t < joints.frames; ++t)
    for (int j = 0; j < joints.joints; ++j)
      for (int c = 0; c < 3; ++c)
        if (!std::isfinite(joints.at(t, j)[c]))
          return InvalidArgumentError(what + ": non-finite value at frame " + std::to_string(t) +
                                      ", joint " + std::to_string(j) + ", axis " +
                                      std::string(1, "xyz"[c]));
  return OkStatus();
}

Joints BailandoPrep(const Joints& joints) {
  LODGE_CHECK(joints.frames >= 1 && joints.joints >= 1, "BailandoPrep: empty joints");
  Joints out = joints;
  const float root0[3] = {joints.xyz[0], joints.xyz[1], joints.xyz[2]};
  for (size_t i = 0; i < out.xyz.size(); ++i) out.xyz[i] = joints.xyz[i] - root0[i % 3];
  return out;
}

Joints LodgePrep(const Joints& joints, int64_t frames) {
  LODGE_CHECK(joints.frames >= 1 && joints.joints >= kLodgeJoints, "LodgePrep: too few joints");
  Joints out;
  out.frames = std::min(frames, joints.frames);
  out.joints = kLodgeJoints;
  out.xyz.resize(out.frames * kLodgeJoints * 3);
  const float* root0 = joints.at(0, 0);
  for (int64_t t = 0; t < out.frames; ++t) {
    for (int j = 0; j < kLodgeJoints; ++j)
      for (int c = 0; c < 3; ++c) out.at(t, j)[c] = joints.at(t, j)[c] - root0[c];
    for (int j = 1; j < kLodgeJoints; ++j)
      for (int c = 0; c < 3; ++c) out.at(t, j)[c] -= out.at(t, 0)[c];
  }
  return out;
}

Joints JointsFromMotion(const motion::Skeleton& skeleton, const motion::Motion& motion) {
  motion::FkResult fk = motion::ForwardKinematics(skeleton, motion);
  Joints out;
  out.frames = fk.frames;
  out.joints = motion::kNumBodyJoints;
  out.xyz = std::move(fk.joints);
  return out;
}

Joints YUpToZUp(const Joints& joints) {
  Joints out = joints;
  for (size_t i = 0; i < out.xyz.size(); i += 3) {
    out.xyz[i + 1] = -joints.xyz[i + 2];
    out.xyz[i + 2] = joints.xyz[i + 1];
  }
  return out;
}

}  // namespace lodge::eval
