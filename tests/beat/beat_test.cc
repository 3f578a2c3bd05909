// lodge::beat against librosa 0.7.2: tempo and beat frames computed from the golden onset
// envelopes (tests/data/golden/features/0.7.2/<clip>/onset_env*.npy and the full song) must
// equal the golden summary.json values (tempo to 1e-3 BPM, beat frames identical).
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/beat/beat_track.h"
#include "common/beat/tempo.h"
#include "tests/util/test_util.h"

namespace lodge::beat {
namespace {

constexpr double kSr = 15360;
constexpr int kHop = 512;
constexpr double kTempoTol = 1e-3;  // BPM (issue #3)

nlohmann::json ReadJson(const std::string& relative) {
  std::ifstream in(lodge::testing::TestDataPath(relative));
  EXPECT_TRUE(in.good()) << relative;
  return nlohmann::json::parse(in);
}

std::vector<float> LoadEnvelope(const std::string& relative) {
  NpyArray a = lodge::testing::LoadNpy(relative);
  EXPECT_EQ(a.shape.size(), 1u) << relative;
  return a.ToFloat();
}

std::vector<int64_t> ToFrames(const nlohmann::json& j) {
  std::vector<int64_t> v;
  for (const auto& x : j) v.push_back(x.get<int64_t>());
  return v;
}

class ClipTest : public ::testing::TestWithParam<std::string> {};

// start_bpm of a non-AIST name: tempo of the 22050 Hz envelope with the default 120 BPM prior.
TEST_P(ClipTest, StartBpmFrom22050Envelope) {
  const std::string clip = GetParam();
  const nlohmann::json s = ReadJson("golden/features/0.7.2/summary.json")["clips"][clip];
  const std::vector<float> env =
      LoadEnvelope("golden/features/0.7.2/" + clip + "/onset_env_22050.npy");
  StatusOr<double> bpm = EstimateTempo(env, 22050, kHop, kDefaultStartBpm);
  ASSERT_TRUE(bpm.ok()) << bpm.status().ToString();
  EXPECT_NEAR(*bpm, s["start_bpm_from_22050_load"].get<double>(), kTempoTol);
}

TEST_P(ClipTest, TempoAndBeats) {
  const std::string clip = GetParam();
  const nlohmann::json s = ReadJson("golden/features/0.7.2/summary.json")["clips"][clip];
  const std::vector<float> env = LoadEnvelope("golden/features/0.7.2/" + clip + "/onset_env.npy");
  const double start_bpm = s["start_bpm_from_22050_load"].get<double>();

  StatusOr<double> tempo = EstimateTempo(env, kSr, kHop, start_bpm);
  ASSERT_TRUE(tempo.ok()) << tempo.status().ToString();
  EXPECT_NEAR(*tempo, s["tempo_with_same_prior"].get<double>(), kTempoTol);

  StatusOr<BeatTrackResult> r = BeatTrack(env, kSr, kHop, start_bpm, kDefaultTightness);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_NEAR(r->tempo, s["beat_track_tempo"].get<double>(), kTempoTol);
  EXPECT_EQ(r->beat_frames, ToFrames(s["beats"]));

  // Decoupled check: the same envelope with the default 120 BPM prior.
  StatusOr<BeatTrackResult> r120 = BeatTrack(env, kSr, kHop, 120.0, kDefaultTightness);
  ASSERT_TRUE(r120.ok()) << r120.status().ToString();
  EXPECT_NEAR(r120->tempo, s["beat_track_start_bpm_120"]["tempo"].get<double>(), kTempoTol);
  EXPECT_EQ(r120->beat_frames, ToFrames(s["beat_track_start_bpm_120"]["beats"]));
}

INSTANTIATE_TEST_SUITE_P(Golden072, ClipTest,
                         ::testing::Values("battle", "elvish", "click120", "battle_edge5s"));

TEST(FullSong, StartBpmTempoAndBeats) {
  const nlohmann::json s = ReadJson("golden/features/fullsong/summary.json")["songs"]["revelation"];
  const std::vector<float> env22 =
      LoadEnvelope("golden/features/fullsong/revelation/onset_env_22050.npy");
  StatusOr<double> start_bpm = EstimateTempo(env22, 22050, kHop, kDefaultStartBpm);
  ASSERT_TRUE(start_bpm.ok()) << start_bpm.status().ToString();
  EXPECT_NEAR(*start_bpm, s["start_bpm"].get<double>(), kTempoTol);

  const std::vector<float> env = LoadEnvelope("golden/features/fullsong/revelation/onset_env.npy");
  ASSERT_EQ(static_cast<int64_t>(env.size()), s["n_frames"].get<int64_t>());
  StatusOr<BeatTrackResult> r = BeatTrack(env, kSr, kHop, *start_bpm, kDefaultTightness);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_NEAR(r->tempo, s["tempo"].get<double>(), kTempoTol);
  EXPECT_EQ(r->beat_frames, ToFrames(s["beats"]));
}

TEST(TempoGrid, WindowLengths) {
  EXPECT_EQ(TempogramWindow(15360, 512), 240);
  EXPECT_EQ(TempogramWindow(22050, 512), 344);
}

TEST(BadInput, ClearErrors) {
  const std::vector<float> env(100, 1.0f);
  EXPECT_FALSE(EstimateTempo({}, kSr, kHop).ok());
  EXPECT_FALSE(EstimateTempo(env, kSr, kHop, 0.0).ok());
  EXPECT_FALSE(EstimateTempo(env, kSr, kHop, -5.0).ok());
  EXPECT_FALSE(EstimateTempo(env, 0.0, kHop).ok());
  EXPECT_FALSE(EstimateTempo(env, kSr, 0).ok());
  std::vector<float> bad = env;
  bad[7] = std::numeric_limits<float>::quiet_NaN();
  StatusOr<double> t = EstimateTempo(bad, kSr, kHop);
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.status().message().find("7"), std::string::npos) << t.status().message();
  EXPECT_FALSE(BeatTrack(bad, kSr, kHop, 120).ok());
  EXPECT_FALSE(BeatTrack(env, kSr, kHop, 120, 0.0).ok());
  EXPECT_FALSE(BeatTrack({}, kSr, kHop, 120).ok());
}

TEST(EdgeCases, SilenceAndTinyInputs) {
  // All-zero envelope: librosa returns tempo 0 and no beats.
  const std::vector<float> zeros(300, 0.0f);
  StatusOr<BeatTrackResult> r = BeatTrack(zeros, kSr, kHop, 120);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->tempo, 0.0);
  EXPECT_TRUE(r->beat_frames.empty());
  // A 4-frame envelope (0.1 s of audio) gives a finite tempo and no crash.
  const std::vector<float> tiny = {0.0f, 0.0f, 0.0f, 1.0f};
  StatusOr<BeatTrackResult> rt = BeatTrack(tiny, kSr, kHop, 120);
  ASSERT_TRUE(rt.ok()) << rt.status().ToString();
  EXPECT_TRUE(std::isfinite(rt->tempo));
  for (int64_t b : rt->beat_frames) EXPECT_LT(b, 4);
}

}  // namespace
}  // namespace lodge::beat
