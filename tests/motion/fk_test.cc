// Forward kinematics vs the official do_smplxfk (golden/fk, synthetic rest joints) and
// analytic poses on the default skeleton.
#include "common/motion/fk.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "common/motion/rotation.h"
#include "tests/util/test_util.h"

namespace lodge::motion {
namespace {

using ::lodge::testing::AbsolutelyClose;
using ::lodge::testing::LoadNpy;

Skeleton GoldenSkeleton() {
  const NpyArray j = LoadNpy("golden/fk/rest_joints.npy");
  auto s = SkeletonFromRestJoints(j.data<float>(), j.shape, "golden/fk/rest_joints.npy");
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return s.ok() ? *s : Skeleton{};
}

// (T, 55, 3) golden -> its first 22 joints.
std::vector<float> Body22(const NpyArray& a) {
  const int64_t T = a.shape[0];
  std::vector<float> out(T * kNumBodyJoints * 3);
  for (int64_t t = 0; t < T; ++t)
    for (int i = 0; i < kNumBodyJoints * 3; ++i)
      out[t * kNumBodyJoints * 3 + i] = a.data<float>()[t * kNumSmplxJoints * 3 + i];
  return out;
}

Motion IdentityMotion(int64_t frames) {
  Motion m;
  m.frames = frames;
  m.data.assign(frames * kMotionDims, 0.0f);
  for (int64_t t = 0; t < frames; ++t)
    for (int j = 0; j < kNumBodyJoints; ++j) {
      m.data[t * kMotionDims + kRotationOffset + 6 * j] = 1.0f;
      m.data[t * kMotionDims + kRotationOffset + 6 * j + 4] = 1.0f;
    }
  return m;
}

TEST(Fk, RodriguesMatchesOfficialBatchRodrigues) {
  const NpyArray aa = LoadNpy("golden/fk/axis_angle.npy");
  const NpyArray ref = LoadNpy("golden/fk/rotmat_rodrigues.npy");
  const int64_t n = aa.num_elements() / 3;
  std::vector<float> R(n * 9);
  for (int64_t i = 0; i < n; ++i) BatchRodrigues(aa.data<float>() + 3 * i, &R[9 * i]);
  EXPECT_TRUE(AbsolutelyClose("rotmat_rodrigues", R.data(), ref.data<float>(), ref.shape, 1e-6));
  // Zero axis-angle gives exactly I thanks to the 1e-8 shift.
  const float zero[3] = {0, 0, 0};
  float I[9];
  BatchRodrigues(zero, I);
  for (int i = 0; i < 9; ++i) EXPECT_EQ(I[i], i % 4 == 0 ? 1.0f : 0.0f);
}

TEST(Fk, RestPoseReproducesGoldenRestPoseJoints) {
  const Skeleton s = GoldenSkeleton();
  const NpyArray ref = LoadNpy("golden/fk/rest_pose_joints.npy");
  ASSERT_EQ(ref.shape, (std::vector<int64_t>{1, kNumSmplxJoints, 3}));
  const FkResult r = ForwardKinematics(s, IdentityMotion(1));
  const std::vector<float> want = Body22(ref);
  EXPECT_TRUE(AbsolutelyClose("rest_pose_joints", r.joints.data(), want.data(), {1, 22, 3}, 5e-6));
  // And the rest joints themselves.
  EXPECT_TRUE(AbsolutelyClose("rest_joints", r.joints.data(), s.rest.data(), {22, 3}, 5e-6));
}

// End to end: motion_139 -> joints (golden/fk README "Suggested checks": 5e-6 m on all
// entries when 6D->matrix and matrix->quaternion are bit-exact, which rotation_test shows).
TEST(Fk, EndToEndMatchesOfficialDoSmplxFk) {
  const Skeleton s = GoldenSkeleton();
  const NpyArray motion_npy = LoadNpy("golden/fk/motion_139.npy");
  const NpyArray ref = LoadNpy("golden/fk/joints.npy");
  ASSERT_EQ(ref.shape, (std::vector<int64_t>{64, kNumSmplxJoints, 3}));
  auto motion = MotionFromArray(motion_npy.data<float>(), motion_npy.shape[0], "motion_139");
  ASSERT_TRUE(motion.ok()) << motion.status().ToString();
  const FkResult r = ForwardKinematics(s, *motion);
  const std::vector<float> want = Body22(ref);
  EXPECT_TRUE(AbsolutelyClose("joints (all 22, incl. sign-ambiguous)", r.joints.data(), want.data(),
                              {64, 22, 3}, 5e-6));
  // Frame 0 is all identity with root 0: exactly the rest pose.
  EXPECT_TRUE(AbsolutelyClose("frame 0", r.joints.data(), s.rest.data(), {22, 3}, 5e-6));
  // Contacts carried through unchanged.
  for (int64_t t = 0; t < 64; ++t)
    for (int c = 0; c < kContactDims; ++c)
      EXPECT_EQ(r.contacts[t * kContactDims + c], motion->contacts(t)[c]);
}

// Analytic pose on the default skeleton: only the left elbow bends 90 degrees about z.
TEST(Fk, NinetyDegreeElbowMovesOnlyTheForearm) {
  const Skeleton& s = DefaultSkeleton();
  Motion m = IdentityMotion(1);
  const float aa[3] = {0, 0, static_cast<float>(M_PI / 2)};
  constexpr int kElbow = 18, kWrist = 20;
  AxisAngleToRot6d(aa, &m.data[kRotationOffset + 6 * kElbow]);
  m.data[kRootOffset + 1] = 1.28f;  // root height
  const FkResult r = ForwardKinematics(s, m);
  for (int j = 0; j < kNumBodyJoints; ++j) {
    if (j == kWrist) continue;
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(r.joints[3 * j + c], s.rest[3 * j + c] + (c == 1 ? 1.28f : 0.0f), 1e-6) << j;
  }
  // Rz(90): (x, y, z) -> (-y, x, z) applied to the forearm.
  const float bx = s.rest[3 * kWrist] - s.rest[3 * kElbow];
  const float by = s.rest[3 * kWrist + 1] - s.rest[3 * kElbow + 1];
  const float bz = s.rest[3 * kWrist + 2] - s.rest[3 * kElbow + 2];
  const float* e = &r.joints[3 * kElbow];
  EXPECT_NEAR(r.joints[3 * kWrist + 0], e[0] - by, 1e-6);
  EXPECT_NEAR(r.joints[3 * kWrist + 1], e[1] + bx, 1e-6);
  EXPECT_NEAR(r.joints[3 * kWrist + 2], e[2] + bz, 1e-6);
}

// Default skeleton: feet on the floor at LODGE's typical root height.
TEST(Fk, DefaultSkeletonStandsOnTheFloor) {
  const Skeleton& s = DefaultSkeleton();
  EXPECT_TRUE(s.is_default);
  constexpr float kFineDanceRootHeight = 1.28f;  // spec §3.4: trans_y ~ 1.28 puts toes at 0
  EXPECT_NEAR(s.rest[3 * 10 + 1] + kFineDanceRootHeight, 0.0f, 0.02f);
  EXPECT_NEAR(s.rest[3 * 11 + 1] + kFineDanceRootHeight, 0.0f, 0.02f);
  EXPECT_GT(s.rest[3 * 15 + 1] + kFineDanceRootHeight, 1.4f);  // head above 1.4 m
  EXPECT_GT(s.rest[3 * 1], 0.0f);                              // left is +x in SMPL-X
}

TEST(Fk, SkeletonRejectsBadShapesAndValues) {
  const float v[6] = {0, 0, 0, 0, 0, 0};
  auto bad = SkeletonFromRestJoints(v, {2, 3}, "x.npy");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("x.npy"), std::string::npos);
  std::vector<float> nan(66, 0.0f);
  nan[7] = NAN;
  auto bad2 = SkeletonFromRestJoints(nan.data(), {22, 3}, "y.npy");
  ASSERT_FALSE(bad2.ok());
  EXPECT_NE(bad2.status().message().find("joint 2"), std::string::npos);
}

TEST(Motion, RejectsWrongShapeAndNaN) {
  const std::string dir = ::lodge::testing::ScratchDir();
  std::vector<float> v(10 * 138, 0.0f);
  ASSERT_TRUE(WriteNpy(dir + "/bad.npy", MakeNpyFloat32({10, 138}, v.data())).ok());
  auto a = LoadMotionNpy(dir + "/bad.npy");
  ASSERT_FALSE(a.ok());
  EXPECT_EQ(a.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(a.status().message().find("(10, 138)"), std::string::npos) << a.status().message();
  Motion m = IdentityMotion(5);
  m.data[3 * kMotionDims + kRotationOffset + 6 * 2 + 1] = NAN;
  ASSERT_TRUE(WriteNpy(dir + "/nan.npy", MakeNpyFloat32({5, kMotionDims}, m.data.data())).ok());
  auto b = LoadMotionNpy(dir + "/nan.npy");
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.status().message().find("frame 3"), std::string::npos) << b.status().message();
  EXPECT_NE(b.status().message().find("joint 2"), std::string::npos) << b.status().message();
  auto c = LoadMotionNpy(dir + "/missing.npy");
  EXPECT_FALSE(c.ok());
  // (1, T, 139) is accepted.
  ASSERT_TRUE(
      WriteNpy(dir + "/b.npy", MakeNpyFloat32({1, 5, kMotionDims}, IdentityMotion(5).data.data()))
          .ok());
  auto d = LoadMotionNpy(dir + "/b.npy");
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  EXPECT_EQ(d->frames, 5);
}

}  // namespace
}  // namespace lodge::motion
