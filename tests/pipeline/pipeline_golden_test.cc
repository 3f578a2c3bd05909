// The golden end-to-end run pipeline_T2600 (infer_lodge.py on F[:2600], tiny models, soft 1.0,
// genre Popping, ctrnorm-1 seed 51) reproduced in --compat official mode, every recorded
// intermediate compared: global x0 at step 0, global sample, global output files, key motions
// before/after render_sample's edits, local music and genre, value, mask, local sample, final
// concatenation. Tolerance max |err| <= 1e-4 on sampler outputs (golden README "Tolerances");
// 1e-3 on what passes through the unnormalize + 6D round trip (it amplifies ~1e-6 sample
// differences on ill-conditioned rows of the random tiny model; shown below by round-tripping
// the golden samples themselves). Observed errors are printed.
#include <gtest/gtest.h>

#include <cstdio>

#include "common/pipeline/constraints.h"
#include "common/pipeline/generate.h"
#include "common/pipeline/genre.h"
#include "tests/pipeline/tiny_model.h"
#include "tests/util/test_util.h"

namespace lodge::pipeline {
namespace {

using ::lodge::testing::AbsolutelyClose;
using ::lodge::testing::Compare;
using ::lodge::testing::LoadNpy;
constexpr int kD = 139;
constexpr double kTol = 1e-4;

TEST(PipelineGolden, T2600OfficialModeReproducesEveryIntermediate) {
  auto model_or = pipeline_testing::TinyModel();
  ASSERT_TRUE(model_or.ok()) << model_or.status().ToString();
  const LodgeModel& model = **model_or;
  const std::vector<float> F = pipeline_testing::MusicRows(0, 2600);

  GenerateOptions o;
  o.mode = CompatMode::kOfficial;
  o.seed = 51;
  o.generator = random::NoiseGenerator::kCtrNorm1;
  o.genre = *ParseGenre("Popping", 16, "genre");
  o.local_sampler.soft = 1.0f;
  o.threads = 0;
  auto plan = PlanSong(2600, model.config().pipeline, o.mode);
  ASSERT_TRUE(plan.ok());
  const std::vector<float> music = PlanMusic(*plan, F.data(), 35);

  // Global stage, recording x0 of the first step of every window.
  std::vector<float> x0_step0(3 * 104 * kD);
  GlobalStageOptions g;
  g.seed = o.seed;
  g.generator = o.generator;
  g.observer = [&](int w, const diffusion::StepInfo& s) {
    if (s.step == 0) std::copy(s.x0, s.x0 + 104 * kD, x0_step0.begin() + w * 104 * kD);
    return true;
  };
  auto global = RunGlobalStage(model, *plan, music, g);
  ASSERT_TRUE(global.ok()) << global.status().ToString();
  const auto report = [](const std::string& what, const float* a, const NpyArray& b, double tol) {
    const auto r = Compare(a, b.data<float>(), b.num_elements());
    std::printf("[ observed ] %s: max |err| = %.3g\n", what.c_str(), r.max_abs_err);
    EXPECT_TRUE(AbsolutelyClose(what, a, b.data<float>(), b.shape, tol));
  };
  report("global x0 step 0", x0_step0.data(), LoadNpy("golden/pipeline_T2600/global_x0_step0.npy"), kTol);
  report("global sample", global->normalized.data(), LoadNpy("golden/pipeline_T2600/global_sample_normalized.npy"), kTol);
  // The unnormalize + 6D round trip (Gram-Schmidt, atan2) amplifies the sample's ~1e-6 error on
  // ill-conditioned 6D rows of the random tiny model. Applied to the golden sample itself it
  // reproduces the golden files closely, which shows the larger error is amplification:
  {
    NpyArray golden_sample = LoadNpy("golden/pipeline_T2600/global_sample_normalized.npy");
    std::vector<float> rt = golden_sample.ToFloat();
    ToOutputMotion(model.normalizer(), rt.data(), 3 * 104);
    report("round trip of the golden global sample", rt.data(), LoadNpy("golden/pipeline_T2600/global_output_files.npy"), 1e-5);
  }
  report("global output files", global->motion.data(), LoadNpy("golden/pipeline_T2600/global_output_files.npy"), 1e-3);

  std::vector<std::vector<float>> keys;
  auto jobs = BuildSegmentJobs(model, *plan, music, *global, o, &keys);
  ASSERT_TRUE(jobs.ok()) << jobs.status().ToString();
  ASSERT_EQ(jobs->size(), 10u);
  std::vector<float> all_keys, all_after, all_cond, all_value;
  for (int i = 0; i < 10; ++i) {
    all_keys.insert(all_keys.end(), keys[i].begin(), keys[i].end());
    std::vector<float> edited = keys[i];
    ASSERT_TRUE(BuildWindowConstraint(model.normalizer(), edited.data(), 256).ok());
    all_after.insert(all_after.end(), edited.begin(), edited.end());
    const SegmentJob& j = (*jobs)[i];
    all_cond.insert(all_cond.end(), j.music.begin(), j.music.end());
    all_value.insert(all_value.end(), j.constraint.value.begin(), j.constraint.value.end());
    EXPECT_EQ(j.genre, LoadNpy("golden/pipeline_T2600/local_genre.npy").data<int64_t>()[i]);
    EXPECT_EQ(j.noise.batch_index, i);
    EXPECT_EQ(j.noise.batch_size, 10);
    EXPECT_EQ(j.noise.invocation, 1u);
    const std::vector<uint8_t> dense = diffusion::DenseMask(j.constraint.mask, 256, kD);
    const NpyArray mask = LoadNpy("golden/pipeline_T2600/mask_uint8_one_window.npy");
    EXPECT_TRUE(std::equal(dense.begin(), dense.end(), mask.data<uint8_t>())) << "mask of window " << i;
  }
  // Key motions, their edits and the value derive from the round-tripped global output and carry
  // its amplified error (pipeline_unit_test checks the same stages from the golden global output:
  // bitwise key rows, value within 1e-5).
  report("key motions unnormalized", all_keys.data(), LoadNpy("golden/pipeline_T2600/key_motions_unnormalized.npy"), 1e-3);
  report("key motions after render_sample", all_after.data(),
         LoadNpy("golden/pipeline_T2600/key_motions_after_render_sample.npy"), 1e-3);
  report("local music (incl. the tail offset)", all_cond.data(), LoadNpy("golden/pipeline_T2600/local_cond.npy"), 0.0);
  report("value", all_value.data(), LoadNpy("golden/pipeline_T2600/value.npy"), 1e-3);

  auto segments = RunSegments(model, *jobs, 0, nullptr);
  ASSERT_TRUE(segments.ok()) << segments.status().ToString();
  std::vector<float> local;
  for (const SegmentResult& r : *segments) local.insert(local.end(), r.normalized.begin(), r.normalized.end());
  report("local sample", local.data(), LoadNpy("golden/pipeline_T2600/local_sample_normalized.npy"), kTol);
  auto song = Stitch(*plan, *segments);
  ASSERT_TRUE(song.ok());
  {
    NpyArray golden_local = LoadNpy("golden/pipeline_T2600/local_sample_normalized.npy");
    std::vector<float> rt = golden_local.ToFloat();
    ToOutputMotion(model.normalizer(), rt.data(), 2560);
    report("round trip of the golden local sample", rt.data(), LoadNpy("golden/pipeline_T2600/final_concat.npy"), 1e-5);
  }
  report("final concat", song->data(), LoadNpy("golden/pipeline_T2600/final_concat.npy"), 1e-3);
}

}  // namespace
}  // namespace lodge::pipeline
