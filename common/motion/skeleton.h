// The body skeleton used by the forward kinematics and the exporters: the 22 SMPL-X body
// joints (names, parents; spec §3.1, §3.4) and their rest positions J (metres, y up, the
// SMPL-X rest frame in which the pelvis sits at about y = -0.35 and the toes at y = -1.28,
// so that LODGE's root heights of about 1.28 m put the feet on the floor).
//
// Where J comes from:
//   - a bundle's `skeleton.rest_joints` tensor, (55, 3) float32, which `lodge convert
//     --skeleton` copies from the user's own `smplx_neu_J_1.npy` (docs/architecture.md; the
//     project must not embed SMPL-X values - licensing note at the top of the spec). Only
//     the first 22 rows are used: the other 33 joints (jaw, eyes, hands) have zero rotation
//     and never move a body joint;
//   - a .npy file with shape (55, 3), (52, 3) or (22, 3) (SkeletonFromNpy);
//   - DefaultSkeleton(): hand-made proportions of an adult of about 1.66 m (own
//     measurements, symmetric, rounded to the centimetre), clearly NOT the SMPL-X rest
//     joints; joints land where a SMPL-X user would expect them to within a few centimetres,
//     good enough to look at a dance, not to compute metrics that compare with the paper.
//
// Thread safety: Skeleton is an immutable value; DefaultSkeleton() returns a const& to a
// function-local static.
#ifndef LODGE_COMMON_MOTION_SKELETON_H_
#define LODGE_COMMON_MOTION_SKELETON_H_

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "common/base/status.h"

namespace lodge::motion {

// SMPL-X body joints 0..21 (spec §3.1).
inline constexpr int kNumBodyJoints = 22;
// Rows of a full SMPL-X rest-joint file (smplx_neu_J_1.npy, bundle `skeleton.rest_joints`).
inline constexpr int kNumSmplxJoints = 55;
// The bundle tensor holding the user's rest joints (docs/architecture.md, "The bundle").
inline constexpr std::string_view kRestJointsTensor = "skeleton.rest_joints";

// smplfk.smplx_parents for the body: [-1,0,0,0,1,2,3,4,5,6,7,8,9,9,9,12,13,14,16,17,18,19].
const std::array<int, kNumBodyJoints>& BodyParents();
// "pelvis", "left_hip", ..., "right_wrist" (SMPL-X names, spec §3.1).
const std::array<std::string_view, kNumBodyJoints>& BodyJointNames();

struct Skeleton {
  // Rest joint positions J_j, metres, y up: rest[3*j + c].
  std::array<float, 3 * kNumBodyJoints> rest{};
  // Where J came from, for logs and sidecars ("default (hand-made, not SMPL-X)", a path, ...).
  std::string source;
  // True for DefaultSkeleton().
  bool is_default = false;
};

// The built-in default (see the file comment).
const Skeleton& DefaultSkeleton();

// From rest joints of shape (N, 3), N in {22, 52, 55} (the first 22 rows are used). Rejects
// other shapes and non-finite values with InvalidArgument naming `what`.
StatusOr<Skeleton> SkeletonFromRestJoints(const float* data, const std::vector<int64_t>& shape,
                                          const std::string& what);
// From a .npy file (float32 or float64) as above.
StatusOr<Skeleton> SkeletonFromNpy(const std::string& path);

}  // namespace lodge::motion

#endif  // LODGE_COMMON_MOTION_SKELETON_H_
