// Unit tests of the parts the golden data does not cover: LODGE's foot-skating ratio on a
// hand-made case, motion/joint file loading and its errors, BAS's error cases.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "common/base/npy.h"
#include "common/eval/beat_align.h"
#include "common/eval/evaluate.h"
#include "common/eval/foot.h"
#include "tests/util/test_util.h"

namespace lodge::eval {
namespace {

Joints Zeros(int64_t frames, int joints = kLodgeJoints) {
  Joints j;
  j.frames = frames;
  j.joints = joints;
  j.xyz.assign(frames * joints * 3, 0.0f);
  return j;
}

// Left foot: in contact (ankle 5 cm, toe 0) in all 10 frames, its ankle slides 3 cm per frame
// in x over frames 0..4 (|mean(dx, dz)| = 1.5 cm > 1 cm at the transitions 0->1 .. 3->4).
// Right foot: lifted (ankle 50 cm) except frames 8, 9, where it stands still.
TEST(FootSkating, CountsSlidingContactFrames) {
  Joints j = Zeros(10);
  for (int64_t t = 0; t < 10; ++t) {
    j.at(t, kLAnkle)[1] = 0.05f;
    j.at(t, kLAnkle)[0] = 0.03f * static_cast<float>(std::min<int64_t>(t, 4));
    j.at(t, kRAnkle)[1] = t >= 8 ? 0.05f : 0.5f;
  }
  const FootSkatingResult r = FootSkating(j);
  EXPECT_DOUBLE_EQ(r.left, 4.0 / 10.0);
  EXPECT_DOUBLE_EQ(r.right, 0.0 / 2.0);
}

// The ground is the lower toe of frame 0 (the mean when the toes are within 2 cm): lifting
// everything by 1 m changes nothing.
TEST(FootSkating, GroundFromFirstFrameToes) {
  Joints j = Zeros(10);
  for (int64_t t = 0; t < 10; ++t) {
    j.at(t, kLAnkle)[1] = 0.05f;
    j.at(t, kLAnkle)[0] = 0.03f * static_cast<float>(t);
    j.at(t, kRAnkle)[1] = 0.5f;
  }
  Joints lifted = j;
  for (size_t i = 1; i < lifted.xyz.size(); i += 3) lifted.xyz[i] += 1.0f;
  EXPECT_DOUBLE_EQ(FootSkating(lifted).left, FootSkating(j).left);
  EXPECT_DOUBLE_EQ(FootSkating(j).left, 9.0 / 10.0);
}

TEST(BeatAlign, EmptyBeatsAreErrors) {
  EXPECT_FALSE(BeatAlignScore({}, {3}).ok());
  EXPECT_FALSE(BeatAlignScore({3}, {}).ok());
  auto s = BeatAlignScore({10, 20}, {10, 23});
  ASSERT_TRUE(s.ok());
  EXPECT_DOUBLE_EQ(*s, (1.0 + std::exp(-9.0 / 18.0)) / 2);
}

std::string WriteArray(const std::string& name, std::vector<int64_t> shape,
                       const std::vector<float>& v) {
  const std::string path = testing::ScratchDir() + "/" + name;
  EXPECT_TRUE(WriteNpy(path, MakeNpyFloat32(std::move(shape), v.data())).ok());
  return path;
}

// Identity rotations: FK puts every joint at its rest position plus the root translation.
TEST(LoadJointsFile, MotionGoesThroughFk) {
  const int64_t T = 5;
  std::vector<float> m(T * 139, 0.0f);
  for (int64_t t = 0; t < T; ++t) {
    m[t * 139 + 4] = 0.1f * static_cast<float>(t);
    for (int k = 0; k < 22; ++k) {
      m[t * 139 + 7 + 6 * k] = 1;
      m[t * 139 + 7 + 6 * k + 4] = 1;
    }
  }
  const std::string path = WriteArray("m.npy", {T, 139}, m);
  auto l = LoadJointsFile(path, motion::DefaultSkeleton());
  ASSERT_TRUE(l.ok()) << l.status().ToString();
  EXPECT_TRUE(l->from_motion);
  ASSERT_EQ(l->joints.joints, 22);
  const auto& rest = motion::DefaultSkeleton().rest;
  for (int j = 0; j < 22; ++j)
    EXPECT_NEAR(l->joints.at(4, j)[0], rest[3 * j] + 0.4f, 1e-5) << "joint " << j;
}

// With the jaw/eye rest joints (rows 22, 23 of a 55-row file) the FK has 24 joints; with
// identity rotations they sit at rest + root, and the body joints are unchanged.
TEST(JointsFromMotion, FaceJointsFollowTheHead) {
  const int64_t T = 3;
  std::vector<float> m(T * 139, 0.0f);
  for (int64_t t = 0; t < T; ++t) {
    m[t * 139 + 5] = 0.2f * static_cast<float>(t);
    for (int k = 0; k < 22; ++k) {
      m[t * 139 + 7 + 6 * k] = 1;
      m[t * 139 + 7 + 6 * k + 4] = 1;
    }
  }
  auto motion = motion::MotionFromArray(m.data(), T, "m");
  ASSERT_TRUE(motion.ok());
  const FaceRest face = {0.0f, 0.3f, 0.05f, 0.03f, 0.35f, 0.08f};
  const Joints body = JointsFromMotion(motion::DefaultSkeleton(), *motion);
  const Joints with_face = JointsFromMotion(motion::DefaultSkeleton(), *motion, face);
  ASSERT_EQ(with_face.joints, 24);
  for (int64_t t = 0; t < T; ++t) {
    for (int j = 0; j < 22; ++j)
      for (int c = 0; c < 3; ++c) EXPECT_EQ(with_face.at(t, j)[c], body.at(t, j)[c]);
    for (int k = 0; k < 2; ++k)
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(with_face.at(t, 22 + k)[c], face[3 * k + c] + m[t * 139 + 4 + c], 1e-6);
  }
}

TEST(LoadJointsFile, BadShapesNameTheFile) {
  const std::string a = WriteArray("a.npy", {5, 138}, std::vector<float>(5 * 138, 0.0f));
  auto s = LoadJointsFile(a, motion::DefaultSkeleton());
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find(a + ": expected a motion (T, 139)"), std::string::npos)
      << s.status().ToString();
  const std::string b = WriteArray("b.npy", {5, 10, 3}, std::vector<float>(150, 0.0f));
  s = LoadJointsFile(b, motion::DefaultSkeleton());
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find(b + ": joints (T, J, 3) need J >= 22"), std::string::npos)
      << s.status().ToString();
}

// LODGE's music beats of a 120 BPM click track (clicks every 15 frames from frame 9/10): the
// tracker locks onto the clicks (its start_bpm comes from the upstream 22050-Hz-mislabelled
// tempo, only a prior).
TEST(MusicBeatsLodge, ClickTrackBeatsEvery15Frames) {
  auto beats = MusicBeatsLodge(testing::TestDataPath("golden/features/audio/click120.wav"));
  ASSERT_TRUE(beats.ok()) << beats.status().ToString();
  ASSERT_GE(beats->size(), 30u);
  int on_grid = 0;
  for (size_t i = 1; i < beats->size(); ++i) on_grid += ((*beats)[i] - (*beats)[i - 1]) == 15;
  EXPECT_GE(on_grid, static_cast<int>(beats->size()) - 3);
  EXPECT_FALSE(MusicBeatsLodge("/nonexistent/song.wav").ok());
}

TEST(ListInputs, MissingPathIsNotFound) {
  auto s = ListInputs({"/nonexistent/eval/dir"});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kNotFound);
  EXPECT_NE(s.status().message().find("/nonexistent/eval/dir"), std::string::npos);
}

}  // namespace
}  // namespace lodge::eval
