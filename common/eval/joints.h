// Joint sequences and the metric preprocessing of the reference evaluators (spec
// features-metrics.md §3.1).
//
// Joints is (T, J, 3) float32 row-major, metres, SMPL joint order (spec §3.1: 0 root .. 21
// rwrist, 22/23 hands), y up unless a function says otherwise, 30 frames per second.
//
//   BailandoPrep (Bailando/EDGE metrics_new.calc_and_save_feats): every joint minus the first
//     frame's root (float32, as numpy).
//   LodgePrep (LODGE metric/metrics_finedance.py): the first `frames` frames and the first 22
//     joints, minus the first frame's root, then joints 1..21 minus the per-frame root (the root
//     itself stays where it is).
//   JointsFromMotion: LODGE's do_smplxfk of a (T, 139) motion (common/motion/fk.h) with the
//     given skeleton: (T, 22, 3).
//
// Thread safety: value types and pure functions.
#ifndef LODGE_COMMON_EVAL_JOINTS_H_
#define LODGE_COMMON_EVAL_JOINTS_H_

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/motion/motion.h"
#include "common/motion/skeleton.h"

namespace lodge::eval {

// SMPL joint indices used by the metrics (spec §3.1, SMPL_JOINT_NAMES).
enum SmplJoint : int {
  kRoot = 0,
  kLHip = 1,
  kRHip = 2,
  kBelly = 3,
  kLKnee = 4,
  kRKnee = 5,
  kSpine = 6,
  kLAnkle = 7,
  kRAnkle = 8,
  kChest = 9,
  kLToes = 10,
  kRToes = 11,
  kNeck = 12,
  kLInShoulder = 13,
  kRInShoulder = 14,
  kHead = 15,
  kLShoulder = 16,
  kRShoulder = 17,
  kLElbow = 18,
  kRElbow = 19,
  kLWrist = 20,
  kRWrist = 21,
};
// Joints the LODGE features use (metrics_finedance.py: joint3d[:, :22]).
inline constexpr int kLodgeJoints = 22;
// Frames LODGE scores (metrics_finedance.py: data[:1024]).
inline constexpr int64_t kLodgeFrames = 1024;

struct Joints {
  int64_t frames = 0;
  int joints = 0;
  std::vector<float> xyz;  // frames * joints * 3

  const float* at(int64_t t, int j) const { return xyz.data() + (t * joints + j) * 3; }
  float* at(int64_t t, int j) { return xyz.data() + (t * joints + j) * 3; }
};

// Checks shape and finiteness (a NaN names the frame and joint); `what` names the source.
Status ValidateJoints(const Joints& joints, const std::string& what);

// See the file comment. REQUIRES: frames >= 1, joints >= 1 (LodgePrep: joints >= 22).
Joints BailandoPrep(const Joints& joints);
Joints LodgePrep(const Joints& joints, int64_t frames = kLodgeFrames);

// Rest positions of SMPL-X joints 22 (jaw) and 23 (left eye), rows 22, 23 of the 55-row rest
// joints (smplx_neu_J_1.npy / the bundle's skeleton.rest_joints): x, y, z each.
using FaceRest = std::array<float, 6>;
// Rows 22 and 23 of a rest-joints .npy (N >= 24 rows, float32/float64); nullopt for files
// with fewer rows. Errors: unreadable file, not (N, 3).
StatusOr<std::optional<FaceRest>> FaceRestFromNpy(const std::string& path);

// FK of a validated motion: (T, 22, 3), y up. With `face`, (T, 24, 3): joints 22 and 23 hang
// off the head (parent 15) with the zero jaw/eye rotation of LODGE's do_smplxfk, which its BAS
// reads (joint3d[:, :24]).
Joints JointsFromMotion(const motion::Skeleton& skeleton, const motion::Motion& motion,
                        const std::optional<FaceRest>& face = std::nullopt);

// z-up copy of y-up joints: (x, y, z) -> (x, -z, y) (EDGE's PFC frame; a rotation, so lengths
// and horizontal norms are kept).
Joints YUpToZUp(const Joints& joints);

}  // namespace lodge::eval

#endif  // LODGE_COMMON_EVAL_JOINTS_H_
