#include "common/eval/joints.h"

#include <algorithm>
#include <cmath>

#include "common/base/check.h"
#include "common/base/npy.h"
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

StatusOr<std::optional<FaceRest>> FaceRestFromNpy(const std::string& path) {
  LODGE_ASSIGN_OR_RETURN(NpyArray a, ReadNpy(path));
  if (a.shape.size() != 2 || a.shape[1] != 3)
    return InvalidArgumentError(path + ": rest joints must be (N, 3), got " + a.ShapeString());
  if (a.shape[0] < 24) return std::optional<FaceRest>();
  const std::vector<float> v = a.ToFloat();
  FaceRest face;
  std::copy(v.begin() + 22 * 3, v.begin() + 24 * 3, face.begin());
  for (float x : face)
    if (!std::isfinite(x)) return InvalidArgumentError(path + ": non-finite face rest joint");
  return std::optional<FaceRest>(face);
}

Joints JointsFromMotion(const motion::Skeleton& skeleton, const motion::Motion& motion,
                        const std::optional<FaceRest>& face) {
  motion::FkResult fk = motion::ForwardKinematics(skeleton, motion);
  Joints out;
  out.frames = fk.frames;
  if (!face) {
    out.joints = motion::kNumBodyJoints;
    out.xyz = std::move(fk.joints);
    return out;
  }
  constexpr int kFaceParent = kHead;  // smplx_parents[22] = smplx_parents[23] = 15
  out.joints = motion::kNumBodyJoints + 2;
  out.xyz.resize(out.frames * out.joints * 3);
  const float* J = skeleton.rest.data();
  float t[motion::kNumBodyJoints * 3], G[motion::kNumBodyJoints * 9];
  const float zero[3] = {0, 0, 0};
  for (int64_t f = 0; f < out.frames; ++f) {
    // The chain without the root translation gives the head's transform exactly as the FK
    // builds it; the face joints then follow the same float ordering as the body joints.
    motion::ChainFrame(skeleton, &fk.local_rot[f * motion::kNumBodyJoints * 9], zero, t, G);
    std::copy_n(&fk.joints[f * motion::kNumBodyJoints * 3], motion::kNumBodyJoints * 3,
                out.at(f, 0));
    const float* g = G + 9 * kFaceParent;
    const float* root = motion.root(f);
    for (int k = 0; k < 2; ++k) {
      const float rel[3] = {(*face)[3 * k] - J[3 * kFaceParent],
                            (*face)[3 * k + 1] - J[3 * kFaceParent + 1],
                            (*face)[3 * k + 2] - J[3 * kFaceParent + 2]};
      for (int c = 0; c < 3; ++c)
        out.at(f, motion::kNumBodyJoints + k)[c] =
            (((g[3 * c] * rel[0] + g[3 * c + 1] * rel[1]) + g[3 * c + 2] * rel[2]) +
             t[3 * kFaceParent + c]) +
            root[c];
    }
  }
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
