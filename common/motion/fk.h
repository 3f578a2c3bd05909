// Forward kinematics of LODGE's `SMPLX_Skeleton` / `do_smplxfk` (dld/data/render_joints/
// smplfk.py; spec §3.4; golden/fk/README.md), restricted to the 22 body joints (the other 33
// SMPL-X joints have zero rotation and never move a body joint).
//
// Per frame t:
//   aa_j  = Rot6dToAxisAngle(motion[t, 7+6j : 13+6j])      (pytorch3d 0.3.0, rotation.h)
//   R_j   = Rodrigues(aa_j) with the official quirk angle = |aa + 1e-8 (1,1,1)|, dir = aa/angle
//   world: G_0 = [R_0 | J_0], G_j = G_parent(j) [R_j | J_j - J_parent(j)]
//   joints[t, j] = translation of G_j + root(t)                 (metres, y up, no axis swap)
// so the world pelvis is J_0 + root. Float32 throughout, like the official code.
// Inputs: Motion (T, 139) (motion.h) and a Skeleton (skeleton.h). Outputs (T, 22, 3) joints,
// and optionally the intermediates the exporters need (axis-angle, local matrices).
//
// Thread safety: pure functions.
#ifndef LODGE_COMMON_MOTION_FK_H_
#define LODGE_COMMON_MOTION_FK_H_

#include <cstdint>
#include <vector>

#include "common/base/status.h"
#include "common/motion/motion.h"
#include "common/motion/skeleton.h"

namespace lodge::motion {

// SMPLX_Skeleton.batch_rodrigues for one joint: R (row-major) from axis-angle.
void BatchRodrigues(const float aa[3], float R[9]);

// The FK proper for one frame: local matrices R (22 x 9) and root translation -> joints
// (22 x 3). world_rot (22 x 9), if not null, receives the world rotations G_j.
void ChainFrame(const Skeleton& skeleton, const float* local_rot, const float root[3],
                float* joints, float* world_rot = nullptr);

struct FkResult {
  int64_t frames = 0;
  std::vector<float> joints;      // (T, 22, 3) metres, y up
  std::vector<float> axis_angle;  // (T, 22, 3) ax_from_6v, as the SMPL-X parameters
  std::vector<float> local_rot;   // (T, 22, 9) Rodrigues matrices the chain used
  std::vector<float> contacts;    // (T, 4) carried through from dims 0..3
};

// Full FK of a validated motion.
FkResult ForwardKinematics(const Skeleton& skeleton, const Motion& motion);

}  // namespace lodge::motion

#endif  // LODGE_COMMON_MOTION_FK_H_
