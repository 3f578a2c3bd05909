// BVH export: strict grammar, hierarchy, and a round trip through an independent reader whose
// FK must give our joint positions within 1e-4 m on every frame.
#include "common/motion_export/bvh.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "common/base/file_util.h"
#include "tests/motion/bvh_reader.h"
#include "tests/util/test_util.h"

namespace lodge::motion {
namespace {

using ::lodge::testing::BvhFile;
using ::lodge::testing::LoadNpy;

Motion GoldenOutputMotion(int row) {
  // A real (sampler output) motion: golden sampler_global_ddim output_files (2, 104, 139).
  const NpyArray a = LoadNpy("golden/sampler_global_ddim/output_files.npy");
  const int64_t T = a.shape[1];
  auto m = MotionFromArray(a.data<float>() + row * T * kMotionDims, T, "output_files");
  EXPECT_TRUE(m.ok());
  return m.ok() ? *m : Motion{};
}

Motion GoldenFkMotion() {
  // Every rotation category incl. near-pi and raw (non-orthonormal) 6D (golden/fk README).
  const NpyArray a = LoadNpy("golden/fk/motion_139.npy");
  auto m = MotionFromArray(a.data<float>(), a.shape[0], "motion_139");
  EXPECT_TRUE(m.ok());
  return m.ok() ? *m : Motion{};
}

Skeleton GoldenSkeleton() {
  const NpyArray j = LoadNpy("golden/fk/rest_joints.npy");
  return *SkeletonFromRestJoints(j.data<float>(), j.shape, "rest_joints");
}

void ExpectRoundTrip(const Skeleton& skel, const Motion& motion) {
  const std::string path = ::lodge::testing::ScratchDir() + "/dance.bvh";
  ASSERT_TRUE(WriteBvh(path, skel, motion).ok());
  auto text = ReadFileString(path);
  ASSERT_TRUE(text.ok());
  BvhFile bvh;
  std::string error;
  ASSERT_TRUE(::lodge::testing::ParseBvh(*text, &bvh, &error)) << error;

  // Hierarchy: the 22 SMPL-X body joints with their parents, 6 + 21*3 channels, ZYX order.
  ASSERT_EQ(bvh.joints.size(), static_cast<size_t>(kNumBodyJoints));
  EXPECT_EQ(bvh.num_channels, 6 + 3 * (kNumBodyJoints - 1));
  std::map<std::string, int> index;
  for (int j = 0; j < kNumBodyJoints; ++j) index[std::string(BodyJointNames()[j])] = j;
  std::vector<int> file_to_smplx;
  for (const auto& jt : bvh.joints) {
    ASSERT_TRUE(index.count(jt.name)) << jt.name;
    file_to_smplx.push_back(index[jt.name]);
  }
  for (size_t k = 0; k < bvh.joints.size(); ++k) {
    const int j = file_to_smplx[k];
    const int p = bvh.joints[k].parent;
    EXPECT_EQ(p < 0 ? -1 : file_to_smplx[p], BodyParents()[j]) << bvh.joints[k].name;
    const size_t n = bvh.joints[k].channels.size();
    ASSERT_GE(n, 3u);
    EXPECT_EQ(bvh.joints[k].channels[n - 3], "Zrotation");
    EXPECT_EQ(bvh.joints[k].channels[n - 2], "Yrotation");
    EXPECT_EQ(bvh.joints[k].channels[n - 1], "Xrotation");
    // Offsets in centimetres.
    if (p >= 0) {
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(bvh.joints[k].offset[c],
                    100.0 * (skel.rest[3 * j + c] - skel.rest[3 * BodyParents()[j] + c]), 1e-4);
    }
  }
  EXPECT_EQ(bvh.joints[0].channels,
            (std::vector<std::string>{"Xposition", "Yposition", "Zposition", "Zrotation",
                                      "Yrotation", "Xrotation"}));
  EXPECT_EQ(bvh.frames, motion.frames);
  EXPECT_NEAR(bvh.frame_time, 1.0 / 30.0, 1e-7);
  EXPECT_NE(text->find("Frame Time: 0.0333333\n"), std::string::npos);

  // FK of the parsed file (cm -> m) vs our FK, every joint of every frame.
  const std::vector<double> pos = ::lodge::testing::BvhJointPositions(bvh);
  const FkResult fk = ForwardKinematics(skel, motion);
  double worst = 0;
  for (int64_t t = 0; t < motion.frames; ++t)
    for (size_t k = 0; k < bvh.joints.size(); ++k)
      for (int c = 0; c < 3; ++c) {
        const double a = pos[(t * bvh.joints.size() + k) * 3 + c] / 100.0;
        const double b = fk.joints[(t * kNumBodyJoints + file_to_smplx[k]) * 3 + c];
        worst = std::max(worst, std::fabs(a - b));
      }
  EXPECT_LT(worst, 1e-4) << "max |BVH FK - FK| in metres";
  // Euler angles are unwrapped: no channel jumps by a whole turn between frames.
  for (int f = 1; f < bvh.frames; ++f)
    for (int c = 3; c < bvh.num_channels; ++c)
      ASSERT_LT(std::fabs(bvh.values[f][c] - bvh.values[f - 1][c]), 180.0)
          << "frame " << f << " channel " << c;
  ::testing::Test::RecordProperty("max_err_m", std::to_string(worst));
}

TEST(Bvh, RoundTripRealMotionDefaultSkeleton) {
  ExpectRoundTrip(DefaultSkeleton(), GoldenOutputMotion(0));
}
TEST(Bvh, RoundTripRealMotionGoldenSkeleton) {
  ExpectRoundTrip(GoldenSkeleton(), GoldenOutputMotion(1));
}
// Raw 6D, near-pi and tiny rotations (Euler gimbal cases too).
TEST(Bvh, RoundTripEveryRotationCategory) { ExpectRoundTrip(GoldenSkeleton(), GoldenFkMotion()); }

TEST(Bvh, GimbalLockDecomposition) {
  // Ry(90) Rx(30): cos(y) = 0.
  const double c = std::cos(M_PI / 6), s = std::sin(M_PI / 6);
  // Ry(90) = [[0,0,1],[0,1,0],[-1,0,0]]; Rx(30) = [[1,0,0],[0,c,-s],[0,s,c]].
  const float R[9] = {0, float(s), float(c), 0, float(c), float(-s), -1, 0, 0};
  double e[3];
  MatrixToEulerZYX(R, e);
  EXPECT_NEAR(e[1], 90.0, 1e-4);
  // Recompose and compare.
  auto rz = [](double a) {
    return std::array<double, 9>{
        std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1};
  };
  auto ry = [](double a) {
    return std::array<double, 9>{std::cos(a),  0, std::sin(a), 0, 1, 0,
                                 -std::sin(a), 0, std::cos(a)};
  };
  auto rx = [](double a) {
    return std::array<double, 9>{1, 0,           0,          0, std::cos(a), -std::sin(a),
                                 0, std::sin(a), std::cos(a)};
  };
  auto mul = [](const std::array<double, 9>& A, const std::array<double, 9>& B) {
    std::array<double, 9> C{};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        for (int k = 0; k < 3; ++k) C[3 * i + j] += A[3 * i + k] * B[3 * k + j];
    return C;
  };
  const double d2r = M_PI / 180;
  const auto M = mul(mul(rz(e[0] * d2r), ry(e[1] * d2r)), rx(e[2] * d2r));
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(M[i], R[i], 1e-6) << i;
}

// The reader is not tailored to our writer: it reads a third-party BVH (CMU, other channel
// orders, tabs) and rejects malformed text.
TEST(BvhReader, ReadsThirdPartyFileAndRejectsMalformed) {
  auto text = ReadFileString(::lodge::testing::TestDataPath("motion/cmu_standard_tpose.bvh"));
  ASSERT_TRUE(text.ok());
  BvhFile bvh;
  std::string error;
  ASSERT_TRUE(::lodge::testing::ParseBvh(*text, &bvh, &error)) << error;
  EXPECT_EQ(bvh.frames, 3);
  EXPECT_EQ(bvh.joints[0].name, "hip");
  // Malformed variants of our own output.
  const std::string good = BvhText(DefaultSkeleton(), GoldenOutputMotion(0));
  ASSERT_TRUE(::lodge::testing::ParseBvh(good, &bvh, &error)) << error;
  auto broken = [&](std::string s) { return !::lodge::testing::ParseBvh(s, &bvh, &error); };
  std::string s1 = good;
  s1.erase(s1.find("End Site"), 8);  // a leaf without End Site
  EXPECT_TRUE(broken(s1));
  std::string s2 = good;
  s2.replace(s2.find("CHANNELS 3"), 10, "CHANNELS 4");
  EXPECT_TRUE(broken(s2));
  std::string s3 = good.substr(0, good.size() - 12) + "\n";  // last frame short
  EXPECT_TRUE(broken(s3));
  std::string s4 = good;
  s4.replace(s4.find("Frames: 104"), 11, "Frames: 105");
  EXPECT_TRUE(broken(s4));
}

TEST(Bvh, UnwritablePathIsAClearError) {
  const Status s =
      WriteBvh("/nonexistent-dir/x/dance.bvh", DefaultSkeleton(), GoldenOutputMotion(0));
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("/nonexistent-dir/x/dance.bvh"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace lodge::motion

namespace lodge::motion {
namespace {

// OFFSETs are whole tenths of a micrometre (1e-5 cm): float32 noise such as -40.000004 is
// rounded away, and the default skeleton (whole centimetres) gives whole centimetres.
TEST(Bvh, OffsetsAreRoundedToATenthOfAMicrometre) {
  const NpyArray j = ::lodge::testing::LoadNpy("golden/fk/rest_joints.npy");
  const Skeleton skel = *SkeletonFromRestJoints(j.data<float>(), j.shape, "rest_joints");
  const std::string text = BvhText(skel, GoldenOutputMotion(0));
  int offsets = 0;
  for (size_t p = text.find("OFFSET "); p != std::string::npos; p = text.find("OFFSET ", p + 1)) {
    double v[3];
    ASSERT_EQ(std::sscanf(text.c_str() + p, "OFFSET %lf %lf %lf", &v[0], &v[1], &v[2]), 3);
    for (double cm : v) {
      const double tenths = cm * 1e5;
      EXPECT_NEAR(tenths, std::round(tenths), 1e-6) << text.substr(p, 40);
    }
    ++offsets;
  }
  EXPECT_EQ(offsets, 22 + 5);  // every joint + the 5 End Sites
  // The default skeleton's bones are whole centimetres, summed into float32 positions: every
  // joint's OFFSET is a whole centimetre (-5.999990 before the micrometre snap, -40.000004
  // before any); the End Sites point along the last bone.
  const std::string by_default = BvhText(DefaultSkeleton(), GoldenOutputMotion(0));
  std::istringstream lines(by_default);
  int joints = 0;
  bool end_site = false;
  for (std::string line; std::getline(lines, line);) {
    if (line.find("End Site") != std::string::npos) end_site = true;
    double v[3];
    if (std::sscanf(line.c_str(), " OFFSET %lf %lf %lf", &v[0], &v[1], &v[2]) != 3) continue;
    if (!end_site) {
      for (double cm : v) EXPECT_EQ(cm, std::round(cm)) << line;
      ++joints;
    }
    end_site = false;
  }
  EXPECT_EQ(joints, 22);
}

}  // namespace
}  // namespace lodge::motion
