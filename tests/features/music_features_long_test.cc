// A 20-minute song (synthesised, written as a 16-bit WAV at 44.1 kHz stereo) through the whole
// feature chain: works, T = 1 + N/512, finite values. Heavy (tens of seconds on 2 cores).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "common/audio/audio_file.h"
#include "common/features/music_features.h"
#include "tests/util/test_util.h"

namespace lodge::features {
namespace {

TEST(MusicFeaturesLong, TwentyMinutes) {
  const int sr = 44100;
  const int64_t frames = int64_t{20} * 60 * sr;
  std::vector<float> v(static_cast<size_t>(frames * 2));
  for (int64_t f = 0; f < frames; ++f) {
    const double t = static_cast<double>(f) / sr;
    const float x = static_cast<float>((std::fmod(t, 0.5) < 0.02 ? 0.4 : 0.0) +
                                       0.2 * std::sin(2 * M_PI * 440.0 * t));
    v[2 * f] = x;
    v[2 * f + 1] = 0.8f * x;
  }
  const std::string path = testing::ScratchDir() + "/twenty_minutes.wav";
  ASSERT_TRUE(audio::WriteWavFile(path, v.data(), frames, 2, sr).ok());
  v = {};
  const auto f = ComputeMusicFeatures(path);
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  const int64_t n = static_cast<int64_t>(std::ceil(frames * (15360.0 / sr)));
  EXPECT_EQ(f->num_samples, n);
  EXPECT_EQ(f->num_frames(), 1 + n / 512);
  for (Eigen::Index i = 0; i < f->feat.size(); ++i) ASSERT_TRUE(std::isfinite(f->feat.data()[i]));
  EXPECT_NEAR(f->tempo_bpm, 120.0, 1.0);
}

}  // namespace
}  // namespace lodge::features
