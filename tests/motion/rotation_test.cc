// Rotation conversions vs the official pytorch3d 0.3.0 numbers (golden/fk and the
// sampler_global_ddim output round trip).
#include "common/motion/rotation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "common/motion/motion.h"
#include "tests/util/test_util.h"

namespace lodge::motion {
namespace {

using ::lodge::testing::AbsolutelyClose;
using ::lodge::testing::LoadNpy;

constexpr int kJoints = 22;
constexpr int kDims = 139;
constexpr int kRotOffset = 7;  // spec §3.1: [contact 4 | root 3 | 22 x 6D]

// golden/fk: 6D -> matrix is bit-exact with torch's evaluation order (golden/fk/README item 7).
TEST(Rotation, Rot6dToMatrixBitExactOnGoldenFk) {
  const NpyArray motion = LoadNpy("golden/fk/motion_139.npy");
  const NpyArray rotmat = LoadNpy("golden/fk/rotmat_6d.npy");
  ASSERT_EQ(motion.shape, (std::vector<int64_t>{64, kDims}));
  ASSERT_EQ(rotmat.shape, (std::vector<int64_t>{64, kJoints, 3, 3}));
  const int64_t T = motion.shape[0];
  std::vector<float> R(T * kJoints * 9);
  for (int64_t t = 0; t < T; ++t)
    for (int j = 0; j < kJoints; ++j)
      Rot6dToMatrix(motion.data<float>() + t * kDims + kRotOffset + 6 * j,
                    &R[(t * kJoints + j) * 9]);
  int64_t mismatches = 0;
  for (size_t i = 0; i < R.size(); ++i) mismatches += R[i] != rotmat.data<float>()[i];
  EXPECT_EQ(mismatches, 0) << "entries not bit-equal to rotmat_6d.npy";
  EXPECT_TRUE(AbsolutelyClose("rotmat_6d", R.data(), rotmat.data<float>(), rotmat.shape, 2e-6));
}

// Matrix -> quaternion has no transcendentals: bit-exact on the golden matrices.
TEST(Rotation, MatrixToQuaternionBitExactOnGoldenFk) {
  const NpyArray rotmat = LoadNpy("golden/fk/rotmat_6d.npy");
  const NpyArray quat = LoadNpy("golden/fk/quat.npy");
  ASSERT_EQ(quat.shape, (std::vector<int64_t>{64, kJoints, 4}));
  const int64_t n = 64 * kJoints;
  std::vector<float> q(n * 4);
  for (int64_t i = 0; i < n; ++i) MatrixToQuaternion(rotmat.data<float>() + 9 * i, &q[4 * i]);
  int64_t mismatches = 0;
  for (int64_t i = 0; i < n * 4; ++i)
    mismatches += std::memcmp(&q[i], quat.data<float>() + i, sizeof(float)) != 0;
  EXPECT_EQ(mismatches, 0) << "components not bit-equal to quat.npy";
}

TEST(Rotation, QuaternionToAxisAngleMatchesGolden) {
  const NpyArray quat = LoadNpy("golden/fk/quat.npy");
  const NpyArray aa_ref = LoadNpy("golden/fk/axis_angle.npy");
  const int64_t n = 64 * kJoints;
  std::vector<float> aa(n * 3);
  for (int64_t i = 0; i < n; ++i) QuaternionToAxisAngle(quat.data<float>() + 4 * i, &aa[3 * i]);
  EXPECT_TRUE(AbsolutelyClose("axis_angle", aa.data(), aa_ref.data<float>(), aa_ref.shape, 1e-6));
}

// The whole ax_from_6v chain from the motion file.
TEST(Rotation, Rot6dToAxisAngleMatchesGolden) {
  const NpyArray motion = LoadNpy("golden/fk/motion_139.npy");
  const NpyArray aa_ref = LoadNpy("golden/fk/axis_angle.npy");
  std::vector<float> aa(64 * kJoints * 3);
  for (int64_t t = 0; t < 64; ++t)
    for (int j = 0; j < kJoints; ++j)
      Rot6dToAxisAngle(motion.data<float>() + t * kDims + kRotOffset + 6 * j,
                       &aa[(t * kJoints + j) * 3]);
  EXPECT_TRUE(AbsolutelyClose("ax_from_6v", aa.data(), aa_ref.data<float>(), aa_ref.shape, 1e-6));
}

// The official output round trip (render_sample): real sampler output before and after.
TEST(Rotation, Rot6dRoundTripReproducesOfficialOutputFiles) {
  const NpyArray before =
      LoadNpy("golden/sampler_global_ddim/unnormalized_before_6d_roundtrip.npy");
  const NpyArray after = LoadNpy("golden/sampler_global_ddim/output_files.npy");
  ASSERT_EQ(before.shape, (std::vector<int64_t>{2, 104, kDims}));
  ASSERT_EQ(after.shape, before.shape);
  std::vector<float> out = before.ToFloat();
  const int64_t frames = before.shape[0] * before.shape[1];
  for (int64_t f = 0; f < frames; ++f) Rot6dRoundTrip(&out[f * kDims + kRotOffset], kJoints);
  // The round trip must have changed something (the input is not orthonormal 6D)...
  double changed = 0;
  for (size_t i = 0; i < out.size(); ++i)
    changed = std::max(changed, std::fabs(double(out[i]) - before.data<float>()[i]));
  EXPECT_GT(changed, 1e-3);
  // ...and must land on the official numbers (contacts and root untouched).
  EXPECT_TRUE(AbsolutelyClose("output_files", out.data(), after.data<float>(), after.shape, 1e-6));
  // The motion-level helper gives the same numbers.
  std::vector<float> out2 = before.ToFloat();
  ApplyOutputRoundTrip(out2.data(), frames);
  EXPECT_EQ(out2, out);
}

TEST(Rotation, AxisAngleToMatrixAnalytic) {
  // 90 degrees about z maps x to y.
  const float aa[3] = {0, 0, static_cast<float>(M_PI / 2)};
  float q[4], R[9];
  AxisAngleToQuaternion(aa, q);
  QuaternionToMatrix(q, R);
  const float expect[9] = {0, -1, 0, 1, 0, 0, 0, 0, 1};
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(R[i], expect[i], 1e-6) << i;
  float back[3];
  QuaternionToAxisAngle(q, back);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(back[i], aa[i], 1e-6);
  // Identity and the small-angle series give exactly zero / identity.
  const float zero[3] = {0, 0, 0};
  float d[6];
  AxisAngleToRot6d(zero, d);
  const float id6[6] = {1, 0, 0, 0, 1, 0};
  for (int i = 0; i < 6; ++i) EXPECT_EQ(d[i], id6[i]);
  float aa0[3];
  Rot6dToAxisAngle(id6, aa0);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(aa0[i], 0.0f);
}

TEST(Rotation, Rot6dToMatrixIsOrthonormalForRawInput) {
  const float d[6] = {0.3f, -1.2f, 2.0f, 0.7f, 0.1f, -0.4f};
  float R[9];
  Rot6dToMatrix(d, R);
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      double dot = 0;
      for (int k = 0; k < 3; ++k) dot += double(R[3 * a + k]) * R[3 * b + k];
      EXPECT_NEAR(dot, a == b ? 1.0 : 0.0, 1e-6);
    }
  float d2[6];
  MatrixToRot6d(R, d2);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(d2[i], R[i]);
}

}  // namespace
}  // namespace lodge::motion

namespace lodge::motion {
namespace {

// The Mirror of the soft cues (spec §1.6 step 3) uses these conversions on NORMALIZED numbers
// treated as 6D; the golden local sampler's constraint `value` holds the official result
// (rows 60:68 = Mirror(key rows 4:12), rows 188:196 = Mirror(key rows 12:20)). This checks
// the rotation path on the Mirror's inputs (the Mirror itself belongs to common/pipeline).
TEST(Rotation, MirrorPathReproducesOfficialConstraintValue) {
  const NpyArray keys =
      LoadNpy("golden/sampler_local_ddim_soft1/key_motions_after_render_sample.npy");
  const NpyArray value = LoadNpy("golden/sampler_local_ddim_soft1/value.npy");
  ASSERT_EQ(keys.shape, (std::vector<int64_t>{2, 24, kDims}));
  ASSERT_EQ(value.shape, (std::vector<int64_t>{2, 256, kDims}));
  constexpr int kLeft[8] = {1, 4, 7, 10, 13, 16, 18, 20};
  constexpr int kRight[8] = {2, 5, 8, 11, 14, 17, 19, 21};
  int swap[kJoints];
  for (int j = 0; j < kJoints; ++j) swap[j] = j;
  for (int k = 0; k < 8; ++k) swap[kLeft[k]] = kRight[k], swap[kRight[k]] = kLeft[k];
  std::vector<float> got, want;
  for (int b = 0; b < 2; ++b)
    for (int r = 0; r < 16; ++r) {
      const float* in = keys.data<float>() + (b * 24 + 4 + r) * kDims;
      const int out_row = r < 8 ? 60 + r : 188 + (r - 8);
      const float* ref = value.data<float>() + (b * 256 + out_row) * kDims;
      float out[kDims];
      const int contact_order[4] = {1, 0, 3, 2};
      for (int c = 0; c < 4; ++c) out[c] = in[contact_order[c]];
      out[4] = -in[4], out[5] = in[5], out[6] = in[6];
      for (int j = 0; j < kJoints; ++j) {
        float aa[3];
        Rot6dToAxisAngle(in + kRotOffset + 6 * swap[j], aa);
        aa[1] = -aa[1], aa[2] = -aa[2];
        AxisAngleToRot6d(aa, out + kRotOffset + 6 * j);
      }
      // Root dims are never constrained (value holds the hard-cue edits there): compare
      // contacts and rotations, the masked dims.
      for (int d = 0; d < kDims; ++d) {
        if (d >= 4 && d < 7) continue;
        got.push_back(out[d]);
        want.push_back(ref[d]);
      }
    }
  EXPECT_TRUE(AbsolutelyClose("Mirror rows of value", got.data(), want.data(),
                              {static_cast<int64_t>(want.size())}, 1e-6));
}

}  // namespace
}  // namespace lodge::motion
