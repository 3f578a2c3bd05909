// motion::MotionWarnings: a real dance gives none; an all-zero motion, degenerate 6D vectors
// (zero, parallel) and absurd root positions each give one line naming the first frame.
#include "common/motion/motion_checks.h"

#include <gtest/gtest.h>

#include "tests/motion/test_motions.h"
#include "tests/util/test_util.h"

namespace lodge::motion {
namespace {

Motion RealDance() {
  const NpyArray a = ::lodge::testing::LoadNpy("motion/dance_104.npy");
  const int64_t T = a.shape[a.shape.size() - 2];
  return *MotionFromArray(a.ToFloat().data(), T, "dance_104");
}

TEST(MotionWarnings, RealDanceAndPosedMotionGiveNone) {
  EXPECT_TRUE(MotionWarnings(RealDance(), "dance").empty());
  EXPECT_TRUE(MotionWarnings(testing::PosedMotion(60), "posed").empty());
}

TEST(MotionWarnings, AllZeroMotion) {
  Motion m;
  m.frames = 5;
  m.data.assign(5 * kMotionDims, 0.0f);
  const auto w = MotionWarnings(m, "z.npy");
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].rfind("z.npy: the motion is all zeros", 0), 0u) << w[0];
}

TEST(MotionWarnings, ZeroAndParallel6dVectors) {
  Motion m = RealDance();
  float* zero = &m.data[7 * kMotionDims + kRotationOffset + 6 * 4];  // frame 7, joint 4
  for (int c = 0; c < 3; ++c) zero[c] = 0.0f;
  float* parallel = &m.data[9 * kMotionDims + kRotationOffset + 6 * 12];  // frame 9, joint 12
  const float a[6] = {0.6f, 0.8f, 0.0f, 1.2f, 1.6f, 0.0f};
  std::copy(a, a + 6, parallel);
  const auto w = MotionWarnings(m, "d");
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("degenerate 6D rotations"), std::string::npos) << w[0];
  EXPECT_NE(w[0].find("in 2 of " + std::to_string(m.frames) + " frames, first at frame 7"),
            std::string::npos)
      << w[0];
}

TEST(MotionWarnings, AbsurdRootPositions) {
  Motion m = RealDance();
  m.data[11 * kMotionDims + kRootOffset + 2] = 250.0f;  // 250 m along z
  m.data[12 * kMotionDims + kRootOffset + 1] = -40.0f;  // 40 m below the floor
  const auto w = MotionWarnings(m, "d");
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("absurd root positions"), std::string::npos) << w[0];
  EXPECT_NE(w[0].find("in 2 of " + std::to_string(m.frames) + " frames, first at frame 11"),
            std::string::npos)
      << w[0];
}

}  // namespace
}  // namespace lodge::motion
