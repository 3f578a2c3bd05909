// Golden test of the assembled 35-dim feature (ComputeMusicFeatures) against librosa 0.7.2's
// feat35 on the 15360 Hz clips, the EDGE 5 s slice and the full 44.1 kHz song:
//   onset env (col 0), MFCC (1..20): within 1e-4 of the block's max |value|;
//   chroma_cens (21..32): within 1e-3 absolute (values in [0, 1]);
//   peaks (33): identical; beats (34): identical except at most one beat per clip, at either end
//   (reported); start_bpm and tempo equal to 1e-3 BPM.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/audio/audio_file.h"
#include "common/features/music_features.h"
#include "tests/util/test_util.h"

namespace lodge::features {
namespace {

nlohmann::json LoadJson(const std::string& rel) {
  std::ifstream in(testing::TestDataPath(rel));
  return nlohmann::json::parse(in);
}

std::vector<int64_t> Column(const MatrixRMd& m, int col) {
  std::vector<int64_t> f;
  for (int64_t t = 0; t < m.rows(); ++t)
    if (m(t, col) != 0) f.push_back(t);
  return f;
}

// Max |a - b| over columns [c0, c1) and the max |b| there.
std::pair<double, double> BlockError(const MatrixRMd& a, const MatrixRMd& b, int c0, int c1) {
  double err = 0, ref = 0;
  for (int64_t t = 0; t < b.rows(); ++t)
    for (int c = c0; c < c1; ++c) {
      err = std::max(err, std::fabs(a(t, c) - b(t, c)));
      ref = std::max(ref, std::fabs(b(t, c)));
    }
  return {err, ref};
}

// Beats may differ by at most one beat, and only the first or last one.
::testing::AssertionResult BeatsMatch(const std::vector<int64_t>& got,
                                      const std::vector<int64_t>& want) {
  if (got == want) return ::testing::AssertionSuccess();
  auto strip = [](std::vector<int64_t> v, bool front, bool back) {
    if (front && !v.empty()) v.erase(v.begin());
    if (back && !v.empty()) v.pop_back();
    return v;
  };
  for (bool front : {true, false}) {
    const bool back = !front;
    // one extra or one missing or one moved beat at that end
    if (strip(got, front, back) == want || got == strip(want, front, back) ||
        strip(got, front, back) == strip(want, front, back)) {
      std::printf("  note: beats differ at the %s (%zu vs %zu beats)\n", front ? "start" : "end",
                  got.size(), want.size());
      return ::testing::AssertionSuccess();
    }
  }
  return ::testing::AssertionFailure() << "beats differ beyond one end beat: got " << got.size()
                                       << " beats, want " << want.size();
}

NpyArray LoadFeat(const std::string& rel) { return testing::LoadNpy(rel); }

void CheckAgainst(const std::string& what, const MusicFeatures& f, const std::string& feat_rel,
                  double want_start_bpm, double want_tempo) {
  const NpyArray ref_npy = LoadFeat(feat_rel);
  ASSERT_EQ(ref_npy.shape.size(), 2u);
  ASSERT_EQ(ref_npy.shape[1], 35);
  ASSERT_EQ(f.feat.rows(), ref_npy.shape[0]) << what;
  const auto v = ref_npy.ToDouble();
  const MatrixRMd ref = Eigen::Map<const MatrixRMd>(v.data(), ref_npy.shape[0], 35);
  const auto [e_env, r_env] = BlockError(f.feat, ref, kColOnsetEnv, kColMfcc);
  const auto [e_mfcc, r_mfcc] = BlockError(f.feat, ref, kColMfcc, kColChroma);
  const auto [e_chroma, r_chroma] = BlockError(f.feat, ref, kColChroma, kColPeak);
  std::printf(
      "[%s] env %.3g (rel %.3g)  mfcc %.3g (rel %.3g)  chroma %.3g  start_bpm %.6f/%.6f "
      "tempo %.6f/%.6f\n",
      what.c_str(), e_env, e_env / r_env, e_mfcc, e_mfcc / r_mfcc, e_chroma, f.start_bpm,
      want_start_bpm, f.tempo_bpm, want_tempo);
  EXPECT_LE(e_env, 1e-4 * r_env) << what;
  EXPECT_LE(e_mfcc, 1e-4 * r_mfcc) << what;
  EXPECT_LE(e_chroma, 1e-3) << what;
  EXPECT_EQ(Column(f.feat, kColPeak), Column(ref, kColPeak)) << what << " peaks";
  EXPECT_TRUE(BeatsMatch(Column(f.feat, kColBeat), Column(ref, kColBeat))) << what;
  EXPECT_NEAR(f.start_bpm, want_start_bpm, 1e-3) << what;
  EXPECT_NEAR(f.tempo_bpm, want_tempo, 1e-3) << what;
  // The float32 export is the float64 matrix rounded.
  const MatrixRM f32 = f.ToFloat32();
  EXPECT_EQ(f32(0, 1), static_cast<float>(f.feat(0, 1)));
}

class Feat35Clip : public ::testing::TestWithParam<const char*> {};

TEST_P(Feat35Clip, MatchesLibrosa072) {
  const std::string clip = GetParam();
  const nlohmann::json summary = LoadJson("golden/features/0.7.2/summary.json")["clips"][clip];
  const std::string feat = "golden/features/0.7.2/" + clip + "/feat35.npy";
  StatusOr<MusicFeatures> f = [&]() -> StatusOr<MusicFeatures> {
    if (clip != "battle_edge5s") {
      return ComputeMusicFeatures(testing::TestDataPath("golden/features/audio/" + clip + ".wav"));
    }
    // EDGE: the first 5 s (crop_samples 76800 at 15360 Hz), features chopped to 150 frames.
    auto m = audio::DecodeMono(testing::TestDataPath("golden/features/audio/battle.wav"));
    LODGE_CHECK(m.ok(), "%s", m.status().ToString().c_str());
    m->samples.resize(summary["crop_samples"].get<size_t>());
    MusicFeatureOptions o;
    o.max_frames = 150;
    return ComputeMusicFeaturesFromSamples(m->samples, m->sample_rate, "battle_edge5s.wav", o);
  }();
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_EQ(f->start_bpm_source, "tempo_22050");
  CheckAgainst(clip, *f, feat, summary["start_bpm_from_22050_load"].get<double>(),
               summary["beat_track_tempo"].get<double>());
}

INSTANTIATE_TEST_SUITE_P(Clips, Feat35Clip,
                         ::testing::Values("battle", "click120", "elvish", "battle_edge5s"));

TEST(Feat35FullSong, RevelationOgg) {
  const nlohmann::json s = LoadJson("golden/features/fullsong/summary.json")["songs"]["revelation"];
  auto f = ComputeMusicFeatures(
      testing::TestDataPath("golden/features/fullsong/revelation/revelation.ogg"));
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_EQ(f->num_samples, s["n_samples_15360"].get<int64_t>());
  EXPECT_EQ(f->native_sample_rate, 44100);
  CheckAgainst("revelation", *f, "golden/features/fullsong/revelation/feat35.npy",
               s["start_bpm"].get<double>(), s["tempo"].get<double>());
}

TEST(Feat35, StartBpmOptionSkipsTheFallback) {
  MusicFeatureOptions o;
  o.start_bpm = 120;  // summary.json beat_track_start_bpm_120 (the decoupled check)
  auto f = ComputeMusicFeatures(testing::TestDataPath("golden/features/audio/elvish.wav"), o);
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  const nlohmann::json want =
      LoadJson("golden/features/0.7.2/summary.json")["clips"]["elvish"]["beat_track_start_bpm_120"];
  EXPECT_EQ(f->start_bpm_source, "option");
  EXPECT_TRUE(f->onset_env_22050.empty());
  EXPECT_NEAR(f->tempo_bpm, want["tempo"].get<double>(), 1e-3);
  EXPECT_TRUE(BeatsMatch(f->beat_frames, want["beats"].get<std::vector<int64_t>>()));
}

}  // namespace
}  // namespace lodge::features
