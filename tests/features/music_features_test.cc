// Bad and unusual input to ComputeMusicFeatures: each case either works (finite (T, 35) output
// with T = 1 + N/512) or fails with a Status naming the file and the reason — never a crash,
// hang or NaN. Also the AIST++ start_bpm name rule and the librosa-compat parser.
#include "common/features/music_features.h"

#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "common/audio/audio_file.h"
#include "common/base/file_util.h"
#include "tests/util/test_util.h"

namespace lodge::features {
namespace {

// A test "song": a 2 Hz click train over a chord, so onsets, beats and chroma are non-trivial.
std::vector<float> Song(int64_t frames, int channels, double sr) {
  std::vector<float> v(static_cast<size_t>(frames * channels));
  for (int64_t f = 0; f < frames; ++f) {
    const double t = f / sr;
    const double click = std::fmod(t, 0.5) < 0.02 ? 0.5 : 0.0;
    const double tone = 0.1 * (std::sin(2 * M_PI * 261.63 * t) + std::sin(2 * M_PI * 329.63 * t) +
                               std::sin(2 * M_PI * 392.0 * t));
    for (int c = 0; c < channels; ++c)
      v[f * channels + c] = static_cast<float>((click + tone) * (1.0 - 0.1 * c));
  }
  return v;
}

std::string WriteSong(const std::string& name, double seconds, int channels, int sr) {
  const std::string path = testing::ScratchDir() + "/" + name;
  const int64_t frames = static_cast<int64_t>(seconds * sr);
  const auto v = Song(frames, channels, sr);
  const Status s = audio::WriteWavFile(path, v.data(), frames, channels, sr);
  LODGE_CHECK(s.ok(), "%s", s.ToString().c_str());
  return path;
}

void ExpectValid(const StatusOr<MusicFeatures>& f, int64_t samples_15360) {
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_EQ(f->num_samples, samples_15360);
  EXPECT_EQ(f->num_frames(), 1 + samples_15360 / kHopLength);
  EXPECT_EQ(f->feat.cols(), kFeatureDim);
  for (Eigen::Index i = 0; i < f->feat.size(); ++i)
    ASSERT_TRUE(std::isfinite(f->feat.data()[i])) << i;
  EXPECT_GT(f->tempo_bpm, 0);
  EXPECT_FALSE(f->beat_frames.empty());
  EXPECT_FALSE(f->peak_frames.empty());
}

void ExpectErrorNaming(const Status& s, const std::string& path) {
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find(path), std::string::npos) << s.ToString();
}

TEST(MusicFeatures, SevenChannelFileWorks) {
  const std::string path = WriteSong("seven.wav", 6.0, 7, 15360);
  ExpectValid(ComputeMusicFeatures(path), 6 * 15360);
}

TEST(MusicFeatures, EightKilohertzIsUpsampled) {
  const std::string path = WriteSong("low.wav", 6.0, 1, 8000);
  ExpectValid(ComputeMusicFeatures(path), 6 * 15360);  // ceil(48000 * 15360 / 8000)
}

TEST(MusicFeatures, StereoFortyFourKilohertzIsResampled) {
  const std::string path = WriteSong("cd.wav", 4.0, 2, 44100);
  ExpectValid(ComputeMusicFeatures(path),
              static_cast<int64_t>(std::ceil(4.0 * 44100 * (15360.0 / 44100))));
}

TEST(MusicFeatures, TenthOfASecondIsTooShort) {
  const std::string path = WriteSong("short.wav", 0.1, 1, 15360);
  const auto f = ComputeMusicFeatures(path);
  ExpectErrorNaming(f.status(), path);
  EXPECT_EQ(f.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(f.status().message().find("too short"), std::string::npos);
}

TEST(MusicFeatures, HalfASecondWorks) {
  const std::string path = WriteSong("half.wav", 0.5, 1, 15360);
  const auto f = ComputeMusicFeatures(path);
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_EQ(f->num_frames(), 1 + 7680 / 512);
  for (Eigen::Index i = 0; i < f->feat.size(); ++i) ASSERT_TRUE(std::isfinite(f->feat.data()[i]));
}

TEST(MusicFeatures, SilenceGivesFiniteFeaturesWithoutPeaks) {
  const std::string path = testing::ScratchDir() + "/silence.wav";
  std::vector<float> zeros(3 * 15360, 0.0f);
  ASSERT_TRUE(audio::WriteWavFile(path, zeros.data(), zeros.size(), 1, 15360).ok());
  const auto f = ComputeMusicFeatures(path);
  if (f.ok()) {
    for (Eigen::Index i = 0; i < f->feat.size(); ++i) ASSERT_TRUE(std::isfinite(f->feat.data()[i]));
    EXPECT_TRUE(f->peak_frames.empty());
    EXPECT_TRUE(f->beat_frames.empty());
  } else {
    ExpectErrorNaming(f.status(), path);
  }
}

TEST(MusicFeatures, EmptyFileFails) {
  const std::string path = testing::ScratchDir() + "/empty.wav";
  ASSERT_TRUE(WriteFileAtomically(path, std::string_view()).ok());
  const auto f = ComputeMusicFeatures(path);
  ExpectErrorNaming(f.status(), path);
  EXPECT_EQ(f.status().code(), StatusCode::kDataLoss);
}

TEST(MusicFeatures, TextRenamedWavFails) {
  const std::string path = testing::ScratchDir() + "/notes.wav";
  ASSERT_TRUE(WriteFileAtomically(path, std::string_view("just some text, not RIFF\n")).ok());
  const auto f = ComputeMusicFeatures(path);
  ExpectErrorNaming(f.status(), path);
  EXPECT_EQ(f.status().code(), StatusCode::kDataLoss);
}

TEST(MusicFeatures, TruncatedOggFailsOrGivesFiniteFeatures) {
  auto bytes =
      ReadFileBytes(testing::TestDataPath("golden/features/fullsong/revelation/revelation.ogg"));
  ASSERT_TRUE(bytes.ok());
  const std::string path = testing::ScratchDir() + "/cut.ogg";
  ASSERT_TRUE(WriteFileAtomically(path, bytes->data(), bytes->size() / 10).ok());
  MusicFeatureOptions o;
  o.start_bpm = 120;  // keep the test short
  const auto f = ComputeMusicFeatures(path, o);
  if (f.ok()) {
    EXPECT_GT(f->num_frames(), 0);
    EXPECT_LT(f->duration_s, 77.8);
    for (Eigen::Index i = 0; i < f->feat.size(); ++i) ASSERT_TRUE(std::isfinite(f->feat.data()[i]));
  } else {
    ExpectErrorNaming(f.status(), path);
  }
}

TEST(MusicFeatures, NonFiniteSamplesFail) {
  std::vector<float> y(15360, 0.1f);
  y[100] = NAN;
  const auto f = ComputeMusicFeaturesFromSamples(y, 15360, "nan-song");
  ExpectErrorNaming(f.status(), "nan-song");
  EXPECT_EQ(f.status().code(), StatusCode::kInvalidArgument);
}

TEST(MusicFeatures, ThreadCountDoesNotChangeTheResult) {
  const auto v = Song(3 * 22050, 1, 22050);
  MusicFeatureOptions one, two;
  one.num_threads = 1;
  two.num_threads = 2;
  const auto a = ComputeMusicFeaturesFromSamples(v, 22050, "x", one);
  const auto b = ComputeMusicFeaturesFromSamples(v, 22050, "x", two);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->feat, b->feat);
  EXPECT_EQ(a->start_bpm, b->start_bpm);
}

// 44.1 kHz through every split: both resamplers' exact-phase blocks, the STFT workers and the
// CQT's halvings and octave responses run on 1, 2 or 3 threads with identical results.
TEST(MusicFeatures, ThreadCountDoesNotChangeTheResultAt44k) {
  auto v = Song(10 * 44100, 1, 44100);
  uint32_t state = 7;  // a little noise, so that every bin and phase carries signal
  for (float& x : v) {
    state = state * 1664525u + 1013904223u;
    x += static_cast<float>(static_cast<int32_t>(state)) * 1e-11f;
  }
  std::optional<MusicFeatures> ref;
  for (int threads : {1, 2, 3}) {
    MusicFeatureOptions o;
    o.num_threads = threads;
    auto f = ComputeMusicFeaturesFromSamples(v, 44100, "x", o);
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    if (threads == 1) {
      ref = *std::move(f);
      continue;
    }
    EXPECT_EQ(ref->feat, f->feat) << threads;
    EXPECT_EQ(ref->onset_env_22050, f->onset_env_22050) << threads;
    EXPECT_EQ(ref->start_bpm, f->start_bpm) << threads;
  }
}

TEST(StartBpm, AistNameRule) {
  EXPECT_EQ(StartBpmFromAistName("gBR_sBM_cAll_d04_mBR0_ch01"), 80.0);
  EXPECT_EQ(StartBpmFromAistName("gJB_sFM_cAll_d09_mJB5_ch10"), 130.0);
  EXPECT_EQ(StartBpmFromAistName("gHO_sBM_cAll_d19_mHO3_ch03"), 125.0);
  EXPECT_FALSE(StartBpmFromAistName("001").has_value());
  EXPECT_FALSE(StartBpmFromAistName("a_b_c_d_mXX1_e").has_value());
  EXPECT_FALSE(StartBpmFromAistName("a_b_c_d_mBR10").has_value());
}

TEST(LibrosaCompat, OnlyZeroSevenTwo) {
  EXPECT_TRUE(ParseLibrosaCompat("0.7.2").ok());
  EXPECT_EQ(ParseLibrosaCompat("0.10.2").status().code(), StatusCode::kUnimplemented);
  EXPECT_EQ(ParseLibrosaCompat("banana").status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace lodge::features
