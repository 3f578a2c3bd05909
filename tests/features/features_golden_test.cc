// Golden tests of the librosa 0.7.2 feature blocks computed by lodge_features: onset envelope,
// MFCC (both within 1e-4 of each block's max |value|) and onset peak frames (identical), on the
// 15360 Hz clips (golden/features/audio/*.wav, no resampling) and on the full 44.1 kHz song
// decoded by libsndfile and resampled by lodge_audio. Also the 22050 Hz envelope that feeds
// start_bpm (the clips' goldens were made with Debian resampy 0.4.2, which differs from 0.3.1 by
// <= 1.2e-5 in that envelope, see fullsong/summary.json resampy_debian_vs_upstream).
#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

#include "common/audio/audio_file.h"
#include "common/audio/resample.h"
#include "common/audio/stft.h"
#include "common/features/mel.h"
#include "common/features/onset.h"
#include "common/features/spectral.h"
#include "tests/util/test_util.h"

namespace lodge::features {
namespace {

constexpr double kSr = 15360;  // LODGE: FPS 30 * HOP 512
constexpr int kHop = 512;
constexpr double kBlockTol = 1e-4;  // relative to the block's max |value| (task / spec §4)

struct Clip {
  std::string name;
  std::string golden_dir;     // under tests/data/
  std::vector<float> y;       // mono at 15360
  std::vector<float> y22050;  // librosa.load(path) (22050 Hz)
  int64_t crop = -1;          // EDGE 5 s slice
};

std::vector<float> Load(const std::string& rel, double sr) {
  auto m = audio::DecodeMono(testing::TestDataPath(rel));
  LODGE_CHECK(m.ok(), "%s", m.status().ToString().c_str());
  audio::ResampleOptions ro;
  ro.num_threads = 2;
  auto y =
      audio::LibrosaResample(m->samples.data(), m->samples.size(), m->sample_rate, sr, false, ro);
  LODGE_CHECK(y.ok(), "%s", y.status().ToString().c_str());
  return *std::move(y);
}

std::vector<int64_t> OneHotToFrames(const NpyArray& a) {
  std::vector<int64_t> f;
  const auto v = a.ToDouble();
  for (size_t i = 0; i < v.size(); ++i)
    if (v[i] != 0) f.push_back(static_cast<int64_t>(i));
  return f;
}

struct Blocks {
  std::vector<float> env;
  MatrixRM mfcc;
  std::vector<int64_t> peaks;
};

Blocks Compute(std::span<const float> y, double sr) {
  Blocks b;
  auto env = OnsetStrength(y, sr);
  LODGE_CHECK(env.ok(), "%s", env.status().ToString().c_str());
  b.env = *env;
  audio::StftOptions so;
  auto power = audio::PowerSpectrogram(y.data(), y.size(), so);
  LODGE_CHECK(power.ok(), "%s", power.status().ToString().c_str());
  auto mel = MelFilterbank(sr, 2048);
  LODGE_CHECK(mel.ok(), "%s", mel.status().ToString().c_str());
  MatrixRM db = ApplyFilterbank(*power, *mel);
  PowerToDb(&db);
  b.mfcc = Mfcc(db, 20);
  auto peaks = OnsetDetect(b.env, sr, kHop);
  LODGE_CHECK(peaks.ok(), "%s", peaks.status().ToString().c_str());
  b.peaks = *peaks;
  return b;
}

void CheckBlocks(const std::string& what, const Blocks& b, const std::string& dir,
                 const std::vector<int64_t>& want_peaks) {
  const NpyArray env = testing::LoadNpy(dir + "onset_env.npy");
  const NpyArray mfcc = testing::LoadNpy(dir + "mfcc.npy");
  ASSERT_EQ(static_cast<int64_t>(b.env.size()), env.num_elements()) << what;
  ASSERT_EQ(mfcc.shape, (std::vector<int64_t>{b.mfcc.rows(), 20})) << what;
  const auto ce = testing::Compare(b.env.data(), env.data<float>(), env.num_elements());
  const auto cm = testing::Compare(b.mfcc.data(), mfcc.data<float>(), mfcc.num_elements());
  std::printf(
      "[%s] onset env: max|d| %.3g (rel %.3g); mfcc: max|d| %.3g (rel %.3g); peaks %zu vs %zu\n",
      what.c_str(), ce.max_abs_err, ce.rel_err(), cm.max_abs_err, cm.rel_err(), b.peaks.size(),
      want_peaks.size());
  EXPECT_TRUE(testing::RelativelyClose(what + " onset_env", b.env.data(), env.data<float>(),
                                       env.shape, kBlockTol));
  EXPECT_TRUE(testing::RelativelyClose(what + " mfcc", b.mfcc.data(), mfcc.data<float>(),
                                       mfcc.shape, kBlockTol));
  EXPECT_EQ(b.peaks, want_peaks) << what;
}

class ClipGolden : public ::testing::TestWithParam<const char*> {};

TEST_P(ClipGolden, OnsetEnvMfccPeaksMatchLibrosa072) {
  const std::string clip = GetParam();
  const bool edge = clip == "battle_edge5s";
  const std::string wav = "golden/features/audio/" + std::string(edge ? "battle" : clip) + ".wav";
  std::vector<float> y = Load(wav, kSr);
  if (edge) y.resize(76800);  // summary.json crop_samples: the first 5 s
  const Blocks b = Compute(y, kSr);
  const NpyArray peaks = testing::LoadNpy("golden/features/0.7.2/" + clip + "/feat35.npy");
  // Peaks from feat35 column 33 (the EDGE clip's feat35 is chopped to 150 rows: compare those).
  std::vector<int64_t> want;
  const auto f = peaks.ToDouble();
  const int64_t rows = peaks.shape[0];
  for (int64_t t = 0; t < rows; ++t)
    if (f[t * 35 + 33] != 0) want.push_back(t);
  std::vector<int64_t> got;
  for (int64_t p : b.peaks)
    if (p < rows) got.push_back(p);
  Blocks trimmed = b;
  trimmed.peaks = got;
  CheckBlocks(clip, trimmed, "golden/features/0.7.2/" + clip + "/", want);
}

INSTANTIATE_TEST_SUITE_P(Clips, ClipGolden,
                         ::testing::Values("battle", "click120", "elvish", "battle_edge5s"));

TEST(ClipGolden22050, StartBpmEnvelopeMatches) {
  for (const char* clip : {"battle", "click120", "elvish"}) {
    const std::vector<float> y = Load("golden/features/audio/" + std::string(clip) + ".wav", 22050);
    auto env = OnsetStrength(y, 22050);
    ASSERT_TRUE(env.ok());
    const NpyArray ref =
        testing::LoadNpy("golden/features/0.7.2/" + std::string(clip) + "/onset_env_22050.npy");
    ASSERT_EQ(static_cast<int64_t>(env->size()), ref.num_elements()) << clip;
    const auto c = testing::Compare(env->data(), ref.data<float>(), ref.num_elements());
    std::printf("[%s 22050] onset env max|d| %.3g (rel %.3g)\n", clip, c.max_abs_err, c.rel_err());
    EXPECT_TRUE(testing::RelativelyClose(std::string(clip) + " onset_env_22050", env->data(),
                                         ref.data<float>(), ref.shape, kBlockTol));
  }
}

TEST(FullSongGolden, RevelationOggThroughOurDecodeAndResample) {
  const std::string dir = "golden/features/fullsong/revelation/";
  const std::vector<float> y = Load(dir + "revelation.ogg", kSr);
  ASSERT_EQ(y.size(), 1193692u);
  const Blocks b = Compute(y, kSr);
  CheckBlocks("revelation", b, dir, OneHotToFrames(testing::LoadNpy(dir + "peak_onehot.npy")));

  const std::vector<float> y22 = Load(dir + "revelation.ogg", 22050);
  auto env22 = OnsetStrength(y22, 22050);
  ASSERT_TRUE(env22.ok());
  const NpyArray ref22 = testing::LoadNpy(dir + "onset_env_22050.npy");
  ASSERT_EQ(static_cast<int64_t>(env22->size()), ref22.num_elements());
  const auto c = testing::Compare(env22->data(), ref22.data<float>(), ref22.num_elements());
  std::printf("[revelation 22050] onset env max|d| %.3g (rel %.3g)\n", c.max_abs_err, c.rel_err());
  EXPECT_TRUE(testing::RelativelyClose("revelation onset_env_22050", env22->data(),
                                       ref22.data<float>(), ref22.shape, kBlockTol));
}

TEST(MelGolden, BattleDbMatrix) {
  const std::vector<float> y = Load("golden/features/audio/battle.wav", kSr);
  auto power = audio::PowerSpectrogram(y.data(), y.size());
  ASSERT_TRUE(power.ok());
  const NpyArray ref = testing::LoadNpy("golden/features/0.7.2/battle/mel_db.npy");  // (128, T)
  ASSERT_EQ(ref.shape, (std::vector<int64_t>{128, power->rows()}));
  // The golden is the MFCC's dB matrix (fmax = sr/2 = 7680; the onset one, fmax 11025, would
  // have bands 116..127 at the floor).
  auto mel = MelFilterbank(kSr, 2048);
  ASSERT_TRUE(mel.ok());
  MatrixRM db = ApplyFilterbank(*power, *mel);
  PowerToDb(&db);
  const MatrixRM dbt = db.transpose();
  const auto c = testing::Compare(dbt.data(), ref.data<float>(), ref.num_elements());
  std::printf("[battle mel_db] max|d| %.3g (rel %.3g)\n", c.max_abs_err, c.rel_err());
  EXPECT_TRUE(testing::RelativelyClose("battle mel_db", dbt.data(), ref.data<float>(), ref.shape,
                                       kBlockTol));
}

}  // namespace
}  // namespace lodge::features
