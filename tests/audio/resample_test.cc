// Resampler unit tests: filter tables, output lengths, behaviour on simple signals, bad input.
#include "common/audio/resample.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace lodge::audio {
namespace {

TEST(SincFilter, TablesHaveResampyShape) {
  const SincFilter& best = GetSincFilter(ResampleFilter::kKaiserBest);
  EXPECT_EQ(best.half_window.size(), 409601u);  // summary.json resampy_filters half_window_len
  EXPECT_EQ(best.samples_per_crossing, 8192);
  EXPECT_DOUBLE_EQ(best.half_window[0], best.rolloff);  // sinc(0) * kaiser centre (1)
  const SincFilter& fast = GetSincFilter(ResampleFilter::kKaiserFast);
  EXPECT_EQ(fast.half_window.size(), 12289u);
  EXPECT_EQ(fast.samples_per_crossing, 512);
  // The windowed sinc is zero at the sinc's zeros: x = k / (r * P) crossings -> not on the grid,
  // but its sign changes between neighbouring grid points around each zero.
  int sign_changes = 0;
  for (size_t i = 1; i < fast.half_window.size(); ++i)
    sign_changes += (fast.half_window[i - 1] > 0) != (fast.half_window[i] > 0);
  // r * 24 = 20.8 zeros of sinc(r x) in [0, 24].
  EXPECT_EQ(sign_changes, 20);
}

TEST(KaiserWindow, MatchesClosedFormValues) {
  // numpy 1.24 np.kaiser(5, 8.6) = [0.00133251, 0.34039362, 1, 0.34039362, 0.00133251].
  const auto w = KaiserWindow(5, 8.6);
  ASSERT_EQ(w.size(), 5u);
  EXPECT_NEAR(w[0], 0.00133251, 5e-9);
  EXPECT_NEAR(w[1], 0.34039362, 5e-9);
  EXPECT_DOUBLE_EQ(w[2], 1.0);
  EXPECT_DOUBLE_EQ(w[3], w[1]);
  // np.kaiser(7, kaiser_best beta), 2 of the values, to 1 ulp.
  const auto v = KaiserWindow(7, 12.984585247040014);
  EXPECT_NEAR(v[0], 2.05264391e-05, 5e-14);
  EXPECT_NEAR(v[2], 4.90407865e-01, 5e-9);
}

TEST(Resample, LengthsFollowResampyAndLibrosa) {
  std::vector<float> x(1001, 0.5f);
  auto a = ResampyResample(x.data(), x.size(), 44100, 15360);
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->size(), static_cast<size_t>(1001 * (15360.0 / 44100)));  // floor
  auto b = LibrosaResample(x.data(), x.size(), 44100, 15360);
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->size(), static_cast<size_t>(std::ceil(1001 * (15360.0 / 44100))));
  auto same = LibrosaResample(x.data(), x.size(), 15360, 15360);
  ASSERT_TRUE(same.ok());
  EXPECT_EQ(*same, x);
}

TEST(Resample, ConstantStaysConstantAwayFromTheEdges) {
  std::vector<float> x(20000, 0.5f);
  for (ResampleFilter f : {ResampleFilter::kKaiserBest, ResampleFilter::kKaiserFast}) {
    ResampleOptions o;
    o.filter = f;
    for (double sr_new : {8000.0, 15360.0, 22050.0, 30000.0}) {
      auto y = ResampyResample(x.data(), x.size(), 16000, sr_new, o);
      ASSERT_TRUE(y.ok());
      for (size_t i = y->size() / 4; i < 3 * y->size() / 4; ++i) {
        ASSERT_NEAR((*y)[i], 0.5f, 2e-3) << ResampleFilterName(f) << " -> " << sr_new << " @" << i;
      }
    }
  }
}

TEST(Resample, LowToneSurvivesHalving) {
  // A 100 Hz tone at 2 "Hz" -> 1: the CQT's octave halving with scale=True multiplies by sqrt(2).
  const int n = 4000;
  std::vector<float> x(n);
  for (int i = 0; i < n; ++i) x[i] = static_cast<float>(std::sin(2 * M_PI * 0.01 * i));
  ResampleOptions o;
  o.filter = ResampleFilter::kKaiserFast;
  auto y = LibrosaResample(x.data(), n, 2, 1, /*scale=*/true, o);
  ASSERT_TRUE(y.ok());
  ASSERT_EQ(y->size(), 2000u);
  for (int i = 200; i < 1800; ++i) {
    ASSERT_NEAR((*y)[i], std::sqrt(2.0) * std::sin(2 * M_PI * 0.02 * i), 5e-3) << i;
  }
}

TEST(Resample, PhaseLockedLanesEqualThePlainKernel) {
  // Noise-like input; rates with short and long periods, up and down, both filters.
  std::vector<float> x(120000);
  uint32_t state = 12345;
  for (float& v : x) {
    state = state * 1664525u + 1013904223u;
    v = static_cast<float>(static_cast<int32_t>(state)) * 4.6566e-10f;
  }
  const double rates[][2] = {{44100, 15360}, {44100, 22050}, {15360, 22050}, {8000, 15360},
                             {48000, 15360}, {2, 1},         {22050, 15360}, {11025, 15360}};
  for (ResampleFilter f : {ResampleFilter::kKaiserBest, ResampleFilter::kKaiserFast}) {
    for (const auto& r : rates) {
      ResampleOptions plain, lanes;
      plain.filter = lanes.filter = f;
      plain.phase_locked_lanes = false;
      lanes.num_threads = 2;
      auto a = ResampyResample(x.data(), x.size(), r[0], r[1], plain);
      auto b = ResampyResample(x.data(), x.size(), r[0], r[1], lanes);
      ASSERT_TRUE(a.ok() && b.ok());
      ASSERT_EQ(a->size(), b->size());
      int64_t differ = 0;
      for (size_t i = 0; i < a->size(); ++i) differ += (*a)[i] != (*b)[i];
      EXPECT_EQ(differ, 0) << ResampleFilterName(f) << " " << r[0] << " -> " << r[1];
    }
  }
}

TEST(Resample, BadInputIsInvalidArgument) {
  std::vector<float> x(10, 1.0f);
  EXPECT_EQ(ResampyResample(x.data(), 10, 0, 100).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(ResampyResample(x.data(), 10, 100, -1).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(ResampyResample(x.data(), 10, NAN, 100).status().code(), StatusCode::kInvalidArgument);
  // 1 sample at 44.1 kHz -> 0 samples at 15.36 kHz.
  const auto s = ResampyResample(x.data(), 1, 44100, 15360).status();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("too small"), std::string::npos);
  EXPECT_EQ(ResampyResample(x.data(), 0, 100, 200).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace lodge::audio
