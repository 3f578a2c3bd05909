#include "common/motion/skeleton.h"

#include <cmath>

#include "common/base/npy.h"

namespace lodge::motion {

const std::array<int, kNumBodyJoints>& BodyParents() {
  static const std::array<int, kNumBodyJoints> kParents = {-1, 0, 0, 0, 1,  2,  3,  4,  5,  6,  7,
                                                           8,  9, 9, 9, 12, 13, 14, 16, 17, 18, 19};
  return kParents;
}

const std::array<std::string_view, kNumBodyJoints>& BodyJointNames() {
  static const std::array<std::string_view, kNumBodyJoints> kNames = {
      "pelvis",     "left_hip",    "right_hip",    "spine1",     "left_knee",     "right_knee",
      "spine2",     "left_ankle",  "right_ankle",  "spine3",     "left_foot",     "right_foot",
      "neck",       "left_collar", "right_collar", "head",       "left_shoulder", "right_shoulder",
      "left_elbow", "right_elbow", "left_wrist",   "right_wrist"};
  return kNames;
}

const Skeleton& DefaultSkeleton() {
  static const Skeleton kDefault = [] {
    // Hand-made bone vectors (metres; +x = the body's left, +y up, +z forward), chosen for
    // an adult of about 1.66 m, symmetric, rounded to 1 cm. Not derived from SMPL-X.
    // Row j = J_j - J_parent(j); row 0 = the pelvis itself.
    static constexpr float kBones[kNumBodyJoints][3] = {
        {0.00f, -0.35f, 0.01f},    // 0 pelvis (SMPL-X-like rest frame: toes end at y = -1.28)
        {0.07f, -0.09f, -0.01f},   // 1 left_hip
        {-0.07f, -0.09f, -0.01f},  // 2 right_hip
        {0.00f, 0.11f, -0.02f},    // 3 spine1
        {0.04f, -0.38f, 0.00f},    // 4 left_knee
        {-0.04f, -0.38f, 0.00f},   // 5 right_knee
        {0.00f, 0.13f, 0.00f},     // 6 spine2
        {-0.01f, -0.40f, -0.03f},  // 7 left_ankle
        {0.01f, -0.40f, -0.03f},   // 8 right_ankle
        {0.00f, 0.05f, 0.02f},     // 9 spine3
        {0.03f, -0.06f, 0.12f},    // 10 left_foot (toes)
        {-0.03f, -0.06f, 0.12f},   // 11 right_foot
        {0.00f, 0.17f, -0.03f},    // 12 neck
        {0.05f, 0.09f, -0.01f},    // 13 left_collar
        {-0.05f, 0.09f, -0.01f},   // 14 right_collar
        {0.00f, 0.15f, 0.03f},     // 15 head
        {0.11f, 0.04f, -0.01f},    // 16 left_shoulder
        {-0.11f, 0.04f, -0.01f},   // 17 right_shoulder
        {0.26f, 0.00f, -0.02f},    // 18 left_elbow
        {-0.26f, 0.00f, -0.02f},   // 19 right_elbow
        {0.25f, 0.01f, 0.00f},     // 20 left_wrist
        {-0.25f, 0.01f, 0.00f},    // 21 right_wrist
    };
    Skeleton s;
    const auto& parents = BodyParents();
    for (int j = 0; j < kNumBodyJoints; ++j)
      for (int c = 0; c < 3; ++c)
        s.rest[3 * j + c] = kBones[j][c] + (parents[j] < 0 ? 0.0f : s.rest[3 * parents[j] + c]);
    s.source = "default (hand-made proportions, not the SMPL-X rest joints)";
    s.is_default = true;
    return s;
  }();
  return kDefault;
}

StatusOr<Skeleton> SkeletonFromRestJoints(const float* data, const std::vector<int64_t>& shape,
                                          const std::string& what) {
  const bool rows_ok =
      shape.size() == 2 && shape[1] == 3 &&
      (shape[0] == kNumBodyJoints || shape[0] == 52 || shape[0] == kNumSmplxJoints);
  if (!rows_ok) {
    std::string s = "(";
    for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
    return InvalidArgumentError(what +
                                ": rest joints must have shape (55, 3), (52, 3) or (22, 3), got " +
                                s + (shape.size() == 1 ? ",)" : ")"));
  }
  Skeleton s;
  for (int i = 0; i < 3 * kNumBodyJoints; ++i) {
    if (!std::isfinite(data[i]))
      return InvalidArgumentError(what + ": rest joint " + std::to_string(i / 3) +
                                  " is not finite");
    s.rest[i] = data[i];
  }
  s.source = what;
  return s;
}

StatusOr<Skeleton> SkeletonFromNpy(const std::string& path) {
  LODGE_ASSIGN_OR_RETURN(NpyArray a, ReadNpy(path));
  if (a.dtype != NpyDtype::kFloat32 && a.dtype != NpyDtype::kFloat64)
    return InvalidArgumentError(path + ": rest joints must be float32 or float64, got " +
                                NpyDtypeDescr(a.dtype));
  const std::vector<float> v = a.ToFloat();
  if (static_cast<int64_t>(v.size()) < 3 * kNumBodyJoints)
    return SkeletonFromRestJoints(nullptr, a.shape, path);  // reports the shape
  return SkeletonFromRestJoints(v.data(), a.shape, path);
}

}  // namespace lodge::motion
