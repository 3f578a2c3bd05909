// Unit tests of the feature building blocks: Slaney mel scale and filterbank (incl. the 0.7.2
// onset fmax quirk), power_to_db's global top_db floor, the DCT-II ortho, the onset envelope's
// 3-frame shift, and peak_pick's windows and defaults (spec features-metrics.md §2.3-§2.6).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "common/features/mel.h"
#include "common/features/onset.h"
#include "common/features/spectral.h"

namespace lodge::features {
namespace {

TEST(Mel, SlaneyScale) {
  EXPECT_DOUBLE_EQ(HzToMel(0), 0);
  EXPECT_NEAR(HzToMel(1000), 15.0, 1e-12);
  EXPECT_NEAR(HzToMel(500), 7.5, 1e-12);
  EXPECT_NEAR(HzToMel(6400), 15 + 27, 1e-9);  // log step ln(6.4)/27
  for (double hz : {0.0, 123.0, 999.0, 1000.0, 4321.0, 11025.0})
    EXPECT_NEAR(MelToHz(HzToMel(hz)), hz, 1e-9);
}

TEST(Mel, OnsetFmaxQuirkLeavesTwelveEmptyBands) {
  MelOptions o;
  o.fmax = 11025;  // librosa 0.7.2 onset_strength at sr 15360
  auto fb = MelFilterbank(15360, 2048, o);
  ASSERT_TRUE(fb.ok());
  int empty = 0;
  for (int b = 0; b < 128; ++b) empty += fb->row(b).maxCoeff() == 0.0f;
  EXPECT_EQ(empty, 12);
  for (int b = 116; b < 128; ++b) EXPECT_EQ(fb->row(b).maxCoeff(), 0.0f) << b;
  auto full = MelFilterbank(15360, 2048);  // fmax sr/2: no empty band
  ASSERT_TRUE(full.ok());
  for (int b = 0; b < 128; ++b) EXPECT_GT(full->row(b).maxCoeff(), 0.0f) << b;
  EXPECT_EQ(MelFilterbank(15360, 2048, MelOptions{128, 8000, 7000}).status().code(),
            StatusCode::kInvalidArgument);
}

TEST(Mel, SlaneyAreaNormalisation) {
  // Each triangle's area in Hz (weights x bin spacing) is 1 up to discretisation.
  auto fb = MelFilterbank(22050, 4096);
  ASSERT_TRUE(fb.ok());
  const double df = 22050.0 / 4096;
  for (int b : {10, 60, 120}) EXPECT_NEAR(fb->row(b).cast<double>().sum() * df, 1.0, 0.02) << b;
}

// The 8-frame lane projection gives each frame exactly Apply's values (squared and not).
TEST(Mel, LaneProjectionEqualsRowProjection) {
  auto fb = MelFilterbank(15360, 2048);
  ASSERT_TRUE(fb.ok());
  const MelProjector mel(*fb);
  const int nb = 1025;
  std::vector<float> lanes(static_cast<size_t>(nb) * 8), row(nb);
  uint32_t state = 3;
  for (float& v : lanes) {
    state = state * 1664525u + 1013904223u;
    v = static_cast<float>(state >> 8) / 16777216.0f * 10.0f;
  }
  for (bool square : {false, true}) {
    std::vector<float> got(8 * 128), want(128);
    mel.ApplyLanes(lanes.data(), 7, square, got.data(), 128);
    for (int l = 0; l < 7; ++l) {
      for (int k = 0; k < nb; ++k) row[k] = lanes[k * 8 + l];
      mel.Apply(row.data(), square, want.data());
      for (int b = 0; b < 128; ++b)
        ASSERT_EQ(got[l * 128 + b], want[b]) << square << " " << l << " " << b;
    }
  }
}

TEST(Spectral, PowerToDbFloorIsGlobal) {
  MatrixRM s(2, 2);
  s << 1.0f, 1e-12f, 100.0f, 1e-3f;
  PowerToDb(&s);
  EXPECT_FLOAT_EQ(s(1, 0), 20.0f);
  EXPECT_FLOAT_EQ(s(0, 0), 0.0f);
  EXPECT_FLOAT_EQ(s(1, 1), -30.0f);
  EXPECT_FLOAT_EQ(s(0, 1), -60.0f);  // max(20) - 80, not 10 log10(1e-10) = -100
}

TEST(Spectral, MfccIsOrthonormalDct) {
  MatrixRM db = MatrixRM::Zero(1, 128);
  db(0, 5) = 1.0f;
  const MatrixRM c = Mfcc(db, 20);
  ASSERT_EQ(c.cols(), 20);
  EXPECT_NEAR(c(0, 0), std::sqrt(1.0 / 128), 1e-7);
  for (int k = 1; k < 20; ++k)
    EXPECT_NEAR(c(0, k), std::sqrt(2.0 / 128) * std::cos(std::numbers::pi * k * 11 / 256), 1e-7)
        << k;
}

TEST(Onset, EnvelopeShiftAndMean) {
  // dB frames: 0, then +8 dB in band 0 at frame 1, then flat. Flux S[1]-S[0] lands at env[3].
  MatrixRM db = MatrixRM::Zero(6, 4);
  for (int t = 1; t < 6; ++t) db(t, 0) = 8.0f;
  const std::vector<float> env = OnsetStrengthFromDb(db);
  ASSERT_EQ(env.size(), 6u);
  EXPECT_EQ(env[0], 0.0f);
  EXPECT_EQ(env[1], 0.0f);
  EXPECT_EQ(env[2], 0.0f);
  EXPECT_EQ(env[3], 2.0f);  // mean over 4 bands of max(0, diff) = 8 / 4
  EXPECT_EQ(env[4], 0.0f);
  EXPECT_EQ(env[5], 0.0f);
}

TEST(PeakPick, DefaultsAtThirtyFpsAndAt22050) {
  const PeakPickOptions a = OnsetDetectDefaults(15360, 512);
  EXPECT_EQ(a.pre_max, 0);
  EXPECT_EQ(a.post_max, 1);
  EXPECT_EQ(a.pre_avg, 3);
  EXPECT_EQ(a.post_avg, 4);
  EXPECT_EQ(a.wait, 0);
  const PeakPickOptions b = OnsetDetectDefaults(22050, 512);
  EXPECT_EQ(b.pre_max, 1);
  EXPECT_EQ(b.post_max, 1);
  EXPECT_EQ(b.pre_avg, 4);
  EXPECT_EQ(b.post_avg, 5);
  EXPECT_EQ(b.wait, 1);
}

TEST(PeakPick, MeanThresholdWithTruncatedWindows) {
  // Frame n is a peak iff x[n] >= mean(x[n-3 : n+4]) + 0.07 (and x[n] != 0).
  const std::vector<float> x = {1.0f, 0.0f, 0.0f, 0.2f, 0.0f, 0.0f, 0.0f, 0.0f, 0.1f, 0.9f};
  auto p = PeakPick(x, OnsetDetectDefaults(15360, 512));
  ASSERT_TRUE(p.ok());
  // n=0: mean(x[0:4]) = 0.3 -> 1.0 passes. n=3: mean(x[0:7]) = 0.1714 -> 0.2 < 0.2414 fails.
  // n=8: mean(x[5:10]) = 0.2 -> 0.1 fails. n=9: mean(x[6:10]) = 0.25 -> 0.9 passes.
  EXPECT_EQ(*p, (std::vector<int64_t>{0, 9}));
  PeakPickOptions bad;
  bad.post_max = 0;
  EXPECT_EQ(PeakPick(x, bad).status().code(), StatusCode::kInvalidArgument);
}

TEST(PeakPick, WaitSuppressesCloseOnsets) {
  const std::vector<float> x = {0, 1, 0, 1, 0, 0, 0, 1, 0, 0};
  PeakPickOptions o = OnsetDetectDefaults(15360, 512);
  auto all = PeakPick(x, o);
  ASSERT_TRUE(all.ok());
  EXPECT_EQ(*all, (std::vector<int64_t>{1, 3, 7}));
  o.wait = 2;
  auto waited = PeakPick(x, o);
  ASSERT_TRUE(waited.ok());
  EXPECT_EQ(*waited, (std::vector<int64_t>{1, 7}));
}

TEST(OnsetDetect, AllZeroEnvelopeHasNoOnsetsAndInputIsUntouched) {
  const std::vector<float> zeros(50, 0.0f);
  auto p = OnsetDetect(zeros, 15360, 512);
  ASSERT_TRUE(p.ok());
  EXPECT_TRUE(p->empty());
  std::vector<float> env = {0.f, 2.f, 0.f, 0.f, 0.f, 0.f};
  const std::vector<float> copy = env;
  auto q = OnsetDetect(env, 15360, 512);
  ASSERT_TRUE(q.ok());
  EXPECT_EQ(*q, (std::vector<int64_t>{1}));
  EXPECT_EQ(env, copy);
  const std::vector<float> nan = {0.f, NAN};
  EXPECT_EQ(OnsetDetect(nan, 15360, 512).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace lodge::features
