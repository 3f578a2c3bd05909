// Whole-song generation with the tiny networks at 2 DDIM steps per stage (fast): determinism
// over thread counts and execution orders (both generators), the cluster path (jobs sampled one
// by one, shuffled) equal to Generate, the improved mode's guarantees (20-second song, root
// continuity across every window boundary, aligned tail music), and keyframes holding their pose.
#include "common/pipeline/generate.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "common/motion/motion.h"
#include "tests/pipeline/tiny_model.h"
#include "tests/util/test_util.h"

namespace lodge::pipeline {
namespace {

constexpr int kD = motion::kMotionDims;

class GenerateTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto m = pipeline_testing::TinyModel();
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    model_ = new std::shared_ptr<const LodgeModel>(*m);
  }
  static void TearDownTestSuite() { delete model_; }
  const LodgeModel& model() { return **model_; }
  static GenerateOptions Fast(CompatMode mode, random::NoiseGenerator gen, int threads) {
    GenerateOptions o;
    o.mode = mode;
    o.seed = 1234;
    o.generator = gen;
    o.genre = 3;
    o.local_sampler.steps = 2;
    o.global_sampler.steps = 2;
    o.threads = threads;
    return o;
  }
  static std::shared_ptr<const LodgeModel>* model_;
};
std::shared_ptr<const LodgeModel>* GenerateTest::model_ = nullptr;

TEST_F(GenerateTest, SameSeedIsByteIdenticalOnAnyThreadCountAndOrder) {
  const std::vector<float> F = pipeline_testing::MusicRows(0, 1300);  // 5 local windows, 2 global
  for (auto gen : {random::NoiseGenerator::kPhilox, random::NoiseGenerator::kCtrNorm1}) {
    auto one = Generate(model(), F.data(), 1300, 35, Fast(CompatMode::kImproved, gen, 1));
    auto many = Generate(model(), F.data(), 1300, 35, Fast(CompatMode::kImproved, gen, 4));
    ASSERT_TRUE(one.ok()) << one.status().ToString();
    ASSERT_TRUE(many.ok()) << many.status().ToString();
    ASSERT_EQ(one->motion.size(), 1300u * kD);
    EXPECT_EQ(
        0, std::memcmp(one->motion.data(), many->motion.data(), one->motion.size() * sizeof(float)))
        << random::NoiseGeneratorName(gen);
    // The cluster path: each job sampled alone, in a shuffled order, then stitched.
    std::vector<SegmentJob> jobs = one->jobs;
    std::shuffle(jobs.begin(), jobs.end(), std::mt19937(7));
    std::vector<SegmentResult> results;
    for (const SegmentJob& j : jobs) {
      auto r = RunSegment(model(), j);
      ASSERT_TRUE(r.ok()) << r.status().ToString();
      results.push_back(*r);
    }
    auto song = Stitch(one->plan, results);
    ASSERT_TRUE(song.ok());
    EXPECT_EQ(0, std::memcmp(one->motion.data(), song->data(), song->size() * sizeof(float)));
    for (float v : one->motion) ASSERT_TRUE(std::isfinite(v));
  }
  // A different seed changes the output.
  GenerateOptions o = Fast(CompatMode::kImproved, random::NoiseGenerator::kPhilox, 0);
  auto a = Generate(model(), F.data(), 1300, 35, o);
  o.seed += 1;
  auto b = Generate(model(), F.data(), 1300, 35, o);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_NE(a->motion, b->motion);
}

TEST_F(GenerateTest, ImprovedTwentySecondSongIsCoveredAndRootContinuous) {
  const int64_t T = 600;  // 20 s at 30 fps: shorter than one global window (1024)
  const std::vector<float> F = pipeline_testing::MusicRows(100, 100 + T);
  auto official = Generate(model(), F.data(), T, 35,
                           Fast(CompatMode::kOfficial, random::NoiseGenerator::kPhilox, 0));
  ASSERT_FALSE(official.ok());
  EXPECT_EQ(official.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(official.status().message().find("1024"), std::string::npos);

  auto r = Generate(model(), F.data(), T, 35,
                    Fast(CompatMode::kImproved, random::NoiseGenerator::kPhilox, 0));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->motion.size(), static_cast<size_t>(T) * kD);
  for (float v : r->motion) ASSERT_TRUE(std::isfinite(v));
  for (int64_t b = 256; b < T; b += 256)
    for (int d : {4, 6}) {
      const float before = r->motion[(b - 1) * kD + d] - r->motion[(b - 2) * kD + d];
      const float across = r->motion[b * kD + d] - r->motion[(b - 1) * kD + d];
      EXPECT_NEAR(across, before, 1e-4) << "boundary " << b << " dim " << d;
    }
}

TEST_F(GenerateTest, RootContinuityAtEveryBoundaryAndAlignedTailMusic) {
  const int64_t T = 2600;
  const std::vector<float> F = pipeline_testing::MusicRows(0, T);
  auto r = Generate(model(), F.data(), T, 35,
                    Fast(CompatMode::kImproved, random::NoiseGenerator::kCtrNorm1, 0));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->plan.local_num, 11);
  ASSERT_EQ(r->motion.size(), static_cast<size_t>(T) * kD);
  for (int i = 0; i < 11; ++i) {
    // Tail alignment: window i always gets F[256 i : 256 (i + 1)] (padded by repetition past T).
    for (int64_t f = 0; f < 256; ++f)
      for (int d = 0; d < 35; ++d)
        ASSERT_EQ(r->jobs[i].music[f * 35 + d], F[((256 * i + f) % T) * 35 + d]) << "window " << i;
  }
  double worst = 0;
  for (int64_t b = 256; b < T; b += 256)
    for (int d : {4, 6}) {
      const float before = r->motion[(b - 1) * kD + d] - r->motion[(b - 2) * kD + d];
      const float across = r->motion[b * kD + d] - r->motion[(b - 1) * kD + d];
      worst = std::max(worst, double(std::abs(across - before)));
    }
  EXPECT_LT(worst, 1e-4);
  // The official mode restarts the root every window and misaligns windows 8 and 9's music.
  auto o = Generate(model(), F.data(), T, 35,
                    Fast(CompatMode::kOfficial, random::NoiseGenerator::kCtrNorm1, 0));
  ASSERT_TRUE(o.ok());
  EXPECT_EQ(o->motion.size(), 2560u * kD);
  EXPECT_NE(o->jobs[8].music, r->jobs[8].music);
  EXPECT_EQ(o->jobs[7].music, r->jobs[7].music);
}

TEST_F(GenerateTest, KeyframesHoldTheirPoseInTheOutput) {
  const int64_t T = 700;
  const std::vector<float> F = pipeline_testing::MusicRows(0, T);
  GenerateOptions o = Fast(CompatMode::kImproved, random::NoiseGenerator::kPhilox, 0);
  std::vector<float> pose = RestPose();
  // A non-trivial pose: joint 3 rotated 0.7 rad about x (6D of its first two rows), contacts 0/1.
  std::vector<float> bent = RestPose();
  const float c = std::cos(0.7f), s = std::sin(0.7f);
  float* j3 = bent.data() + motion::kRotationOffset + 6 * 3;
  j3[0] = 1;
  j3[1] = 0;
  j3[2] = 0;
  j3[3] = 0;
  j3[4] = c;
  j3[5] = -s;
  bent[0] = 0;
  bent[2] = 0;
  o.keyframes = {{0, pose, "kf #0"}, {300, bent, "kf #1"}, {T - 1, pose, "kf #2"}};
  auto r = Generate(model(), F.data(), T, 35, o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  for (const Keyframe& k : o.keyframes) {
    const float* got = r->motion.data() + k.frame * kD;
    for (int d = 0; d < kD; ++d) {
      if (d >= motion::kRootOffset && d < motion::kRotationOffset)
        continue;  // root is never pinned
      EXPECT_NEAR(got[d], k.pose[d], 1e-5) << k.source << " dim " << d;
    }
  }
  // A keyframe outside the song is an error naming it.
  o.keyframes = {{T, pose, "kf #9"}};
  auto bad = Generate(model(), F.data(), T, 35, o);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kOutOfRange);
  EXPECT_NE(bad.status().message().find("kf #9"), std::string::npos);
}

TEST_F(GenerateTest, BadFeaturesAndGenreAreClearErrors) {
  std::vector<float> F = pipeline_testing::MusicRows(0, 600);
  GenerateOptions o = Fast(CompatMode::kImproved, random::NoiseGenerator::kPhilox, 0);
  auto wrong = Generate(model(), F.data(), 600 * 35 / 34, 34, o);
  EXPECT_EQ(wrong.status().code(), StatusCode::kInvalidArgument);
  F[77 * 35 + 5] = NAN;
  auto nan = Generate(model(), F.data(), 600, 35, o);
  EXPECT_EQ(nan.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(nan.status().message().find("frame 77"), std::string::npos);
  F[77 * 35 + 5] = 0;
  o.genre = 16;
  EXPECT_EQ(Generate(model(), F.data(), 600, 35, o).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace lodge::pipeline
