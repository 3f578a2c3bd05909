#include "common/motion/fk.h"

#include <cmath>

#include "common/motion/rotation.h"

namespace lodge::motion {
namespace {

// smplfk batch_rodrigues: `angle = torch.norm(rot_vecs + 1e-8, dim=1)` (spec §3.4).
constexpr float kRodriguesShift = 1e-8f;

// C = A B for row-major 3x3.
inline void MatMul3(const float* A, const float* B, float* C) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      C[3 * i + j] = (A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j]) + A[3 * i + 2] * B[6 + j];
}

}  // namespace

void BatchRodrigues(const float aa[3], float R[9]) {
  const float s0 = aa[0] + kRodriguesShift, s1 = aa[1] + kRodriguesShift,
              s2 = aa[2] + kRodriguesShift;
  const float angle = std::sqrt(std::fma(s2, s2, std::fma(s1, s1, s0 * s0)));
  const float rx = aa[0] / angle, ry = aa[1] / angle, rz = aa[2] / angle;
  const float c = std::cos(angle), s = std::sin(angle);
  const float K[9] = {0, -rz, ry, rz, 0, -rx, -ry, rx, 0};
  float KK[9];
  MatMul3(K, K, KK);
  const float one_minus_cos = 1.0f - c;
  for (int i = 0; i < 9; ++i) {
    const float ident = (i % 4 == 0) ? 1.0f : 0.0f;
    R[i] = (ident + s * K[i]) + one_minus_cos * KK[i];
  }
}

void ChainFrame(const Skeleton& skeleton, const float* local_rot, const float root[3],
                float* joints, float* world_rot) {
  const auto& parents = BodyParents();
  const float* J = skeleton.rest.data();
  float G[kNumBodyJoints][9];
  float t[kNumBodyJoints][3];
  for (int j = 0; j < kNumBodyJoints; ++j) {
    const float* Rl = local_rot + 9 * j;
    const int p = parents[j];
    if (p < 0) {
      for (int i = 0; i < 9; ++i) G[j][i] = Rl[i];
      for (int c = 0; c < 3; ++c) t[j][c] = J[3 * j + c];
      continue;
    }
    const float rel[3] = {J[3 * j] - J[3 * p], J[3 * j + 1] - J[3 * p + 1],
                          J[3 * j + 2] - J[3 * p + 2]};
    MatMul3(G[p], Rl, G[j]);
    for (int c = 0; c < 3; ++c)
      t[j][c] =
          ((G[p][3 * c] * rel[0] + G[p][3 * c + 1] * rel[1]) + G[p][3 * c + 2] * rel[2]) + t[p][c];
  }
  for (int j = 0; j < kNumBodyJoints; ++j) {
    for (int c = 0; c < 3; ++c) joints[3 * j + c] = t[j][c] + root[c];
    if (world_rot)
      for (int i = 0; i < 9; ++i) world_rot[9 * j + i] = G[j][i];
  }
}

FkResult ForwardKinematics(const Skeleton& skeleton, const Motion& motion) {
  FkResult r;
  r.frames = motion.frames;
  const int64_t T = motion.frames;
  r.joints.resize(T * kNumBodyJoints * 3);
  r.axis_angle.resize(T * kNumBodyJoints * 3);
  r.local_rot.resize(T * kNumBodyJoints * 9);
  r.contacts.resize(T * kContactDims);
  for (int64_t f = 0; f < T; ++f) {
    float* aa = &r.axis_angle[f * kNumBodyJoints * 3];
    float* R = &r.local_rot[f * kNumBodyJoints * 9];
    for (int j = 0; j < kNumBodyJoints; ++j) {
      Rot6dToAxisAngle(motion.rot6d(f, j), aa + 3 * j);
      BatchRodrigues(aa + 3 * j, R + 9 * j);
    }
    ChainFrame(skeleton, R, motion.root(f), &r.joints[f * kNumBodyJoints * 3]);
    for (int c = 0; c < kContactDims; ++c) r.contacts[f * kContactDims + c] = motion.contacts(f)[c];
  }
  return r;
}

}  // namespace lodge::motion
