// Pipeline stages that need no network, against the golden pipeline_T2600 / sampler goldens:
// the song plan (provenance table), key motions (global rows -> local windows), constraints
// (normalize + hard-cue edits + Mirror, value and the 40-row mask), the output transform and
// stitching, keyframes, genres and input validation.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "common/base/npy.h"
#include "common/motion/motion.h"
#include "common/pipeline/constraints.h"
#include "common/pipeline/generate.h"
#include "common/pipeline/genre.h"
#include "common/pipeline/global_stage.h"
#include "common/pipeline/job_record.h"
#include "common/pipeline/keyframes.h"
#include "common/pipeline/plan.h"
#include "common/pipeline/segment.h"
#include "tests/util/test_util.h"

namespace lodge::pipeline {
namespace {

using ::lodge::testing::AbsolutelyClose;
using ::lodge::testing::LoadNpy;
constexpr int kD = motion::kMotionDims;

Normalizer GoldenNormalizer() {
  const NpyArray s = LoadNpy("golden/normalizer/scale_.npy"),
                 m = LoadNpy("golden/normalizer/min_.npy");
  auto n = Normalizer::Create(s.ToFloat(), m.ToFloat(), "golden normalizer");
  EXPECT_TRUE(n.ok()) << n.status().ToString();
  return *n;
}

bundle::PipelineConfig Layout() {
  return bundle::PipelineConfig();
}  // FineDance: 1024 / 256 / 8 / 104

TEST(PlanSong, OfficialT2600MatchesTheGoldenProvenance) {
  auto p = PlanSong(2600, Layout(), CompatMode::kOfficial);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ(p->local_num, 10);
  EXPECT_EQ(p->global_num, 3);
  EXPECT_EQ(p->flag, 2);
  EXPECT_EQ(p->output_frames, 2560);
  // manifest global_music_windows: [0,1024], [1024,2048], [1536,2560].
  ASSERT_EQ(p->global_windows.size(), 3u);
  EXPECT_EQ(p->global_windows[0].music_begin, 0);
  EXPECT_EQ(p->global_windows[1].music_begin, 1024);
  EXPECT_EQ(p->global_windows[2].music_begin, 1536);
  // provenance "music used": windows 8, 9 get [1536, 1792], [1792, 2048] (the tail quirk).
  const int64_t used[10] = {0, 256, 512, 768, 1024, 1280, 1536, 1792, 1536, 1792};
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(p->local_windows[i].music_begin, used[i]) << i;
    EXPECT_EQ(p->local_windows[i].output_begin, 256 * i);
  }
}

TEST(PlanSong, ImprovedAlignsTheTailMusicAndCoversTheWholeSong) {
  auto p = PlanSong(2600, Layout(), CompatMode::kImproved);
  ASSERT_TRUE(p.ok());
  EXPECT_EQ(p->local_num, 11);  // ceil(2600 / 256)
  EXPECT_EQ(p->global_num, 3);
  EXPECT_EQ(p->flag, 3);
  EXPECT_EQ(p->output_frames, 2600);
  EXPECT_EQ(p->global_windows[2].music_begin, 2816 - 1024);
  for (int i = 0; i < 11; ++i) EXPECT_EQ(p->local_windows[i].music_begin, 256 * i) << i;  // aligned
}

TEST(PlanSong, ShortSongs) {
  auto official = PlanSong(1000, Layout(), CompatMode::kOfficial);
  ASSERT_FALSE(official.ok());
  EXPECT_EQ(official.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(official.status().message().find("1024"), std::string::npos);
  // A 20-second song (600 frames at 30 fps) in improved mode: 3 local windows, one global window.
  auto p = PlanSong(600, Layout(), CompatMode::kImproved);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ(p->local_num, 3);
  EXPECT_EQ(p->global_num, 1);
  EXPECT_EQ(p->output_frames, 600);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(p->local_windows[i].slot, i);
  EXPECT_EQ(PlanSong(255, Layout(), CompatMode::kImproved).status().code(),
            StatusCode::kFailedPrecondition);
  // Padding repeats the song from its start.
  std::vector<float> f(600 * 2);
  for (size_t i = 0; i < f.size(); ++i) f[i] = float(i);
  const std::vector<float> m = PlanMusic(*p, f.data(), 2);
  ASSERT_EQ(m.size(), 1024u * 2);
  EXPECT_EQ(m[2 * 600], f[0]);
  EXPECT_EQ(m[2 * 1023 + 1], f[2 * (1023 - 600) + 1]);
}

GlobalStageResult GoldenGlobal() {
  GlobalStageResult g;
  const NpyArray a = LoadNpy("golden/pipeline_T2600/global_output_files.npy");
  g.windows = 3;
  g.rows = 104;
  g.motion = a.ToFloat();
  return g;
}

TEST(KeyMotions, MapGlobalRowsToLocalWindowsAsTheOfficialCode) {
  auto p = PlanSong(2600, Layout(), CompatMode::kOfficial);
  ASSERT_TRUE(p.ok());
  const GlobalStageResult g = GoldenGlobal();
  const NpyArray want = LoadNpy("golden/pipeline_T2600/key_motions_unnormalized.npy");
  ASSERT_EQ(want.shape, (std::vector<int64_t>{10, 24, 139}));
  const float* w = want.data<float>();
  for (int i = 0; i < 10; ++i) {
    const std::vector<float> k = KeyMotions(*p, g, i);
    ASSERT_EQ(k.size(), 24u * kD);
    for (int j = 0; j < 24 * kD; ++j)
      ASSERT_EQ(k[j], w[i * 24 * kD + j]) << "window " << i << " element " << j;
  }
}

TEST(Constraints, ReproduceKeyMotionEditsValueAndMaskOfThePipelineGolden) {
  const Normalizer norm = GoldenNormalizer();
  const NpyArray keys = LoadNpy("golden/pipeline_T2600/key_motions_unnormalized.npy");
  const NpyArray after = LoadNpy("golden/pipeline_T2600/key_motions_after_render_sample.npy");
  const NpyArray value = LoadNpy("golden/pipeline_T2600/value.npy");
  const NpyArray mask = LoadNpy("golden/pipeline_T2600/mask_uint8_one_window.npy");
  ASSERT_EQ(mask.num_elements(), 256 * kD);
  double worst_value = 0;
  for (int i = 0; i < 10; ++i) {
    std::vector<float> k(keys.data<float>() + i * 24 * kD, keys.data<float>() + (i + 1) * 24 * kD);
    auto c = BuildWindowConstraint(norm, k.data(), 256);
    ASSERT_TRUE(c.ok()) << c.status().ToString();
    EXPECT_TRUE(AbsolutelyClose("key rows after render_sample, window " + std::to_string(i),
                                k.data(), after.data<float>() + i * 24 * kD, {24, kD}, 1e-6));
    // The Mirror's axis-angle round trip uses libm atan2/sin/cos (rotation.h: <= 1e-6 vs torch).
    auto r = AbsolutelyClose("value, window " + std::to_string(i), c->value.data(),
                             value.data<float>() + i * 256 * kD, {256, kD}, 1e-5);
    EXPECT_TRUE(r) << r.message();
    worst_value = std::max(
        worst_value,
        lodge::testing::Compare(c->value.data(), value.data<float>() + i * 256 * kD, 256 * kD)
            .max_abs_err);
    const std::vector<uint8_t> dense = DenseMask(c->mask, 256, kD);
    for (int j = 0; j < 256 * kD; ++j)
      ASSERT_EQ(dense[j], mask.data<uint8_t>()[j]) << "mask element " << j;
    EXPECT_EQ(c->mask.num_entries(), 40 * 136);
  }
  std::printf("[ observed ] constraint value max |err| over 10 windows: %.3g\n", worst_value);
}

TEST(Constraints, ReproduceTheLocalSamplerGoldenConstraint) {
  const Normalizer norm = GoldenNormalizer();
  const NpyArray keys = LoadNpy("golden/sampler_local_ddim_soft1/key_motions_unnormalized.npy");
  const NpyArray value = LoadNpy("golden/sampler_local_ddim_soft1/value.npy");
  const NpyArray mask = LoadNpy("golden/sampler_local_ddim_soft1/mask_uint8.npy");
  for (int i = 0; i < 2; ++i) {
    std::vector<float> k(keys.data<float>() + i * 24 * kD, keys.data<float>() + (i + 1) * 24 * kD);
    auto c = BuildWindowConstraint(norm, k.data(), 256);
    ASSERT_TRUE(c.ok());
    EXPECT_TRUE(AbsolutelyClose("value", c->value.data(), value.data<float>() + i * 256 * kD,
                                {256, kD}, 1e-5));
    const std::vector<uint8_t> dense = DenseMask(c->mask, 256, kD);
    EXPECT_TRUE(std::equal(dense.begin(), dense.end(), mask.data<uint8_t>() + i * 256 * kD));
  }
}

TEST(Stitch, OfficialIsTheConcatenationOfTheWindowFiles) {
  auto p = PlanSong(2600, Layout(), CompatMode::kOfficial);
  ASSERT_TRUE(p.ok());
  const Normalizer norm = GoldenNormalizer();
  const NpyArray local = LoadNpy("golden/pipeline_T2600/local_sample_normalized.npy");
  const NpyArray final_concat = LoadNpy("golden/pipeline_T2600/final_concat.npy");
  std::vector<SegmentResult> results;
  for (int i = 9; i >= 0; --i) {  // any order
    SegmentResult r;
    r.window_index = i;
    r.frames = 256;
    r.normalized.assign(local.data<float>() + i * 256 * kD,
                        local.data<float>() + (i + 1) * 256 * kD);
    r.motion = r.normalized;
    ToOutputMotion(norm, r.motion.data(), 256);
    results.push_back(r);
  }
  auto song = Stitch(*p, results);
  ASSERT_TRUE(song.ok()) << song.status().ToString();
  ASSERT_EQ(song->size(), 2560u * kD);
  EXPECT_TRUE(AbsolutelyClose("final concat from golden local samples", song->data(),
                              final_concat.data<float>(), {2560, kD}, 1e-5));
  results.pop_back();
  EXPECT_EQ(Stitch(*p, results).status().code(), StatusCode::kInvalidArgument);  // window 0 missing
}

TEST(Stitch, ImprovedRootIsContinuousAcrossEveryWindowBoundary) {
  auto p = PlanSong(1000, Layout(), CompatMode::kImproved);  // 4 windows, cropped to 1000
  ASSERT_TRUE(p.ok());
  std::vector<SegmentResult> results;
  for (int i = 0; i < p->local_num; ++i) {
    SegmentResult r;
    r.window_index = i;
    r.frames = 256;
    r.motion.assign(256 * kD, 0.0f);
    for (int f = 0; f < 256; ++f) {  // each window restarts near 0, as the official windows do
      r.motion[f * kD + 4] = 0.01f * f + 0.1f * i;
      r.motion[f * kD + 5] = 0.9f;
      r.motion[f * kD + 6] = -0.02f * f;
    }
    results.push_back(r);
  }
  auto song = Stitch(*p, results);
  ASSERT_TRUE(song.ok());
  ASSERT_EQ(song->size(), 1000u * kD);
  for (int b = 256; b < 1000; b += 256)
    for (int d : {4, 6}) {
      const float step_before = (*song)[(b - 1) * kD + d] - (*song)[(b - 2) * kD + d];
      const float step_across = (*song)[b * kD + d] - (*song)[(b - 1) * kD + d];
      EXPECT_NEAR(step_across, step_before, 1e-5) << "boundary " << b << " dim " << d;
    }
  EXPECT_EQ((*song)[300 * kD + 5], 0.9f);  // root height untouched
  EXPECT_NEAR((*song)[999 * kD + 4], 0.01f * 999, 1e-3);
}

TEST(Keyframes, ParseRestArrayTimeAndNpyRow) {
  const std::string dir = lodge::testing::ScratchDir();
  std::vector<float> rows(3 * kD);
  for (size_t i = 0; i < rows.size(); ++i) rows[i] = 0.001f * i;
  ASSERT_TRUE(WriteNpy(dir + "/m.npy", MakeNpyFloat32({3, kD}, rows.data())).ok());
  std::string arr = "[";
  for (int i = 0; i < kD; ++i) arr.append(i ? "," : "").append(std::to_string(i == 0 ? 0.5 : 0.0));
  arr += "]";
  const std::string json =
      "{\"keyframes\": [{\"frame\": 3, \"pose\": \"rest\"}, {\"time\": 2.0, \"pose\": " + arr +
      "}, {\"frame\": 7, \"pose\": \"m.npy:2\"}]}";
  std::ofstream(dir + "/k.json") << json;
  auto k = LoadKeyframes(dir + "/k.json", 30);
  ASSERT_TRUE(k.ok()) << k.status().ToString();
  ASSERT_EQ(k->size(), 3u);
  EXPECT_EQ((*k)[0].pose, RestPose());
  EXPECT_EQ((*k)[1].frame, 60);
  EXPECT_EQ((*k)[1].pose[0], 0.5f);
  EXPECT_EQ((*k)[2].pose, std::vector<float>(rows.begin() + 2 * kD, rows.end()));
  for (const char* bad : {"{", "{\"keyframes\": [{\"pose\": \"rest\"}]}",
                          "{\"keyframes\": [{\"frame\": 1, \"pose\": [1, 2]}]}",
                          "{\"keyframes\": [{\"frame\": 1, \"pose\": \"m.npy:9\"}]}",
                          "{\"keyframes\": [{\"frame\": 1, \"time\": 1, \"pose\": \"rest\"}]}"}) {
    auto r = ParseKeyframes(bad, dir, "k.json", 30);
    EXPECT_FALSE(r.ok()) << bad;
    if (!r.ok()) {
      EXPECT_NE(r.status().message().find("k.json"), std::string::npos) << r.status().message();
    }
  }
}

TEST(Keyframes, EnterTheConstraintAsPinnedHardRowsAndRejectFramesOutsideTheSong) {
  auto p = PlanSong(600, Layout(), CompatMode::kImproved);
  ASSERT_TRUE(p.ok());
  const Normalizer norm = GoldenNormalizer();
  std::vector<SegmentJob> jobs(3);
  for (auto& j : jobs) {
    j.constraint.frames = 256;
    j.constraint.channels = kD;
    j.constraint.value.assign(256 * kD, 0.0f);
    j.constraint.mask.soft_rows = {28, 29};
    j.constraint.mask.dims = ConstrainedDims();
  }
  std::vector<Keyframe> k = {{256 + 28, RestPose(), "kf #0"}, {599, RestPose(), "kf #1"}};
  ASSERT_TRUE(ApplyKeyframes(*p, norm, k, jobs).ok());
  EXPECT_EQ(jobs[1].constraint.mask.hard_rows, (std::vector<int32_t>{28}));
  EXPECT_EQ(jobs[1].constraint.mask.pinned_rows, (std::vector<int32_t>{28}));
  EXPECT_EQ(jobs[1].constraint.mask.soft_rows, (std::vector<int32_t>{29}));
  EXPECT_EQ(jobs[2].constraint.mask.pinned_rows, (std::vector<int32_t>{599 - 512}));
  std::vector<float> rest = RestPose();
  norm.Normalize(rest.data(), 1);
  EXPECT_TRUE(std::equal(rest.begin(), rest.end(), jobs[1].constraint.value.begin() + 28 * kD));
  EXPECT_TRUE(diffusion::ValidateConstraint(jobs[1].constraint, "job 1").ok());
  k = {{600, RestPose(), "kf #7"}};
  const Status s = ApplyKeyframes(*p, norm, k, jobs);
  EXPECT_EQ(s.code(), StatusCode::kOutOfRange);
  EXPECT_NE(s.message().find("kf #7"), std::string::npos);
}

TEST(Genre, NamesAndIds) {
  EXPECT_EQ(*ParseGenre("Popping", 16, "--genre"), 1);
  EXPECT_EQ(*ParseGenre("Miao", 16, "--genre"), 8);
  EXPECT_EQ(*ParseGenre("15", 16, "--genre"), 15);
  EXPECT_EQ(ParseGenre("16", 16, "--genre").status().code(), StatusCode::kInvalidArgument);
  auto bad = ParseGenre("Polka", 16, "--genre");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("Polka"), std::string::npos);
  EXPECT_EQ(GenreName(1), "Popping");
}

TEST(ValidateFeatures, RejectsWrongWidthAndNonFinite) {
  std::vector<float> f(10 * 35, 0.5f);
  EXPECT_TRUE(ValidateFeatures(f.data(), 10, 35, 35).ok());
  EXPECT_EQ(ValidateFeatures(f.data(), 10, 34, 35).code(), StatusCode::kInvalidArgument);
  f[3 * 35 + 7] = NAN;
  const Status s = ValidateFeatures(f.data(), 10, 35, 35);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("frame 3 dim 7"), std::string::npos) << s.message();
}

// The job record (docs/job-record.md): the one writer's sections, and AmendJobRecord replacing
// only "outputs" / "run" (byte for byte the writer's output otherwise) and refusing other
// versions.
TEST(JobRecord, AmendReplacesOnlyOutputsAndRunAndRefusesOtherVersions) {
  JobRecord r;
  r.song = "s";
  r.model_hash = "h";
  r.precision = "fp32";
  r.options.seed = 3;
  r.options.genre = 1;
  r.local_steps = 50;
  r.plan = {300, 300, 2, 1, 2};
  r.numerics = "isa=x;precision=fp32;libs=y";
  r.window_numerics = {r.numerics};
  r.run.by = "lodge-coordinator";
  r.run.job_id = "j1";
  const std::string text = JobRecordJson(r);
  EXPECT_NE(text.find("\"format_version\": 2"), std::string::npos) << text;
  EXPECT_NE(text.find("\"genre_name\": \"Popping\""), std::string::npos) << text;
  EXPECT_NE(text.find("\"job_id\": \"j1\""), std::string::npos) << text;
  EXPECT_NE(text.find("\"source\": null"), std::string::npos) << text;
  JobRecordOutputs outputs;
  outputs.exports = {"bvh"};
  JobRecordRun run;
  run.by = "lodge generate";
  run.threads = 4;
  auto amended = AmendJobRecord(text, outputs, &run, "record");
  ASSERT_TRUE(amended.ok()) << amended.status().ToString();
  JobRecord expected = r;
  expected.outputs = outputs;
  expected.run = run;
  EXPECT_EQ(*amended, JobRecordJson(expected));
  auto kept_run = AmendJobRecord(text, outputs, nullptr, "record");
  ASSERT_TRUE(kept_run.ok());
  expected.run = r.run;
  EXPECT_EQ(*kept_run, JobRecordJson(expected));
  auto old = AmendJobRecord(R"({"format": "lodge-motion", "format_version": 1})", outputs, nullptr,
                            "job record of j1");
  ASSERT_FALSE(old.ok());
  EXPECT_EQ(old.status().code(), StatusCode::kDataLoss);
  EXPECT_EQ(old.status().message(),
            "job record of j1 is not a lodge-motion record of version 2: "
            R"({"format": "lodge-motion", "format_version": 1})");
}

}  // namespace
}  // namespace lodge::pipeline
