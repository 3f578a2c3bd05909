// The golden end-to-end run pipeline_T2600 (infer_lodge.py on F[:2600], tiny models, soft 1.0,
// genre Popping, ctrnorm-1 seed 51) reproduced in --compat official mode, every recorded
// intermediate compared: global x0 at step 0, global sample, global output files, key motions
// before/after render_sample's edits, local music and genre, value, mask, local sample, final
// concatenation. Tolerance max |err| <= 1e-4 (golden README "Tolerances") on every array; the
// arrays behind the official output round trip (global output files, key motions, their edits,
// value, final concat) are compared with that tolerance plus an allowance for the round trip's
// measured conditioning at the golden input (tests/util/conditioning.h: on a few 6D rows of the
// random tiny model it turns a 6e-7 sample difference into up to 1.5e-3). Observed errors, and how
// many elements the allowance matters for, are printed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "common/pipeline/constraints.h"
#include "common/pipeline/generate.h"
#include "common/pipeline/genre.h"
#include "tests/pipeline/tiny_model.h"
#include "tests/util/conditioning.h"
#include "tests/util/test_util.h"

namespace lodge::pipeline {
namespace {

using ::lodge::testing::AbsolutelyClose;
using ::lodge::testing::Compare;
using ::lodge::testing::CornerPerturbations;
using ::lodge::testing::ExpectConditionedClose;
using ::lodge::testing::LoadNpy;
using ::lodge::testing::Response;
using ::lodge::testing::Sensitivity;
constexpr int kD = 139;
constexpr double kTol = 1e-4;
// bf16 GEMMs: max |err| of the final motion (official layout) vs fp32 (README "Exactness").
constexpr double kBf16MotionTol = 0.25;  // observed 0.13

void Report(const std::string& what, const float* a, const NpyArray& b, double tol) {
  const auto r = Compare(a, b.data<float>(), b.num_elements());
  std::printf("[ observed ] %s: max |err| = %.3g\n", what.c_str(), r.max_abs_err);
  EXPECT_TRUE(AbsolutelyClose(what, a, b.data<float>(), b.shape, tol));
}

// Everything the official code derives from the global sample before local sampling.
struct GlobalDerived {
  GlobalStageResult global;
  std::vector<std::vector<float>> keys;  // per local window, (24, 139) unnormalized
  std::vector<float> keys_flat, after, cond, value;
  std::vector<SegmentJob> jobs;
};

GlobalDerived Derive(const LodgeModel& model, const SongPlan& plan, const std::vector<float>& music,
                     const GenerateOptions& o, GlobalStageResult global) {
  GlobalDerived d;
  d.global = std::move(global);
  auto jobs = BuildSegmentJobs(model, plan, music, d.global, o, &d.keys);
  EXPECT_TRUE(jobs.ok()) << jobs.status().ToString();
  if (!jobs.ok()) return d;
  d.jobs = std::move(*jobs);
  for (size_t i = 0; i < d.jobs.size(); ++i) {
    d.keys_flat.insert(d.keys_flat.end(), d.keys[i].begin(), d.keys[i].end());
    std::vector<float> edited = d.keys[i];
    EXPECT_TRUE(BuildWindowConstraint(model.normalizer(), edited.data(), 256).ok());
    d.after.insert(d.after.end(), edited.begin(), edited.end());
    d.cond.insert(d.cond.end(), d.jobs[i].music.begin(), d.jobs[i].music.end());
    d.value.insert(d.value.end(), d.jobs[i].constraint.value.begin(),
                   d.jobs[i].constraint.value.end());
  }
  return d;
}

GlobalStageResult FromNormalized(const LodgeModel& model, std::vector<float> normalized,
                                 int windows, int rows) {
  GlobalStageResult g;
  g.windows = windows;
  g.rows = rows;
  g.normalized = std::move(normalized);
  g.motion = g.normalized;
  ToOutputMotion(model.normalizer(), g.motion.data(), static_cast<int64_t>(windows) * rows);
  return g;
}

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
  ASSERT_EQ(global->windows, 3);
  Report("global x0 step 0", x0_step0.data(), LoadNpy("golden/pipeline_T2600/global_x0_step0.npy"),
         kTol);
  Report("global sample", global->normalized.data(),
         LoadNpy("golden/pipeline_T2600/global_sample_normalized.npy"), kTol);

  // The official functions of the global sample, evaluated at the golden sample and at its
  // 1-ulp perturbations: the golden side reproduces the golden files (tight), the perturbations
  // give each derived element's sensitivity.
  const std::vector<float> golden_global =
      LoadNpy("golden/pipeline_T2600/global_sample_normalized.npy").ToFloat();
  const GlobalDerived at_golden =
      Derive(model, *plan, music, o, FromNormalized(model, golden_global, 3, 104));
  // The size of the probe: our global sample's observed error (asserted above to be <= 1e-4).
  const double global_delta =
      std::max(1e-7, Compare(global->normalized.data(), golden_global.data(),
                             static_cast<int64_t>(golden_global.size()))
                         .max_abs_err);
  std::vector<GlobalDerived> moved;
  for (auto& p : CornerPerturbations(golden_global, global_delta))
    moved.push_back(Derive(model, *plan, music, o, FromNormalized(model, std::move(p), 3, 104)));
  const auto response = [&](auto member) {
    std::vector<std::vector<float>> images;
    for (const GlobalDerived& m : moved) images.push_back(m.*member);
    return Response(at_golden.*member, images);
  };
  std::vector<std::vector<float>> motion_images;
  for (const GlobalDerived& m : moved) motion_images.push_back(m.global.motion);
  const std::vector<double> motion_response = Response(at_golden.global.motion, motion_images);
  Report("round trip of the golden global sample", at_golden.global.motion.data(),
         LoadNpy("golden/pipeline_T2600/global_output_files.npy"), 1e-5);

  const GlobalDerived ours = Derive(model, *plan, music, o, *global);
  ASSERT_EQ(ours.jobs.size(), 10u);
  ExpectConditionedClose("global output files", ours.global.motion.data(),
                         LoadNpy("golden/pipeline_T2600/global_output_files.npy"), motion_response,
                         kTol);
  ExpectConditionedClose("key motions unnormalized", ours.keys_flat.data(),
                         LoadNpy("golden/pipeline_T2600/key_motions_unnormalized.npy"),
                         response(&GlobalDerived::keys_flat), kTol);
  ExpectConditionedClose("key motions after render_sample", ours.after.data(),
                         LoadNpy("golden/pipeline_T2600/key_motions_after_render_sample.npy"),
                         response(&GlobalDerived::after), kTol);
  Report("local music (incl. the tail offset)", ours.cond.data(),
         LoadNpy("golden/pipeline_T2600/local_cond.npy"), 0.0);
  ExpectConditionedClose("value", ours.value.data(), LoadNpy("golden/pipeline_T2600/value.npy"),
                         response(&GlobalDerived::value), kTol);
  const NpyArray genre = LoadNpy("golden/pipeline_T2600/local_genre.npy");
  const NpyArray mask = LoadNpy("golden/pipeline_T2600/mask_uint8_one_window.npy");
  for (int i = 0; i < 10; ++i) {
    const SegmentJob& j = ours.jobs[i];
    EXPECT_EQ(j.genre, genre.data<int64_t>()[i]);
    EXPECT_EQ(j.noise.batch_index, i);
    EXPECT_EQ(j.noise.batch_size, 10);
    EXPECT_EQ(j.noise.invocation, 1u);
    const std::vector<uint8_t> dense = diffusion::DenseMask(j.constraint.mask, 256, kD);
    EXPECT_TRUE(std::equal(dense.begin(), dense.end(), mask.data<uint8_t>()))
        << "mask of window " << i;
  }

  auto segments = RunSegments(model, ours.jobs, 0, nullptr);
  ASSERT_TRUE(segments.ok()) << segments.status().ToString();
  std::vector<float> local;
  for (const SegmentResult& r : *segments)
    local.insert(local.end(), r.normalized.begin(), r.normalized.end());
  Report("local sample", local.data(), LoadNpy("golden/pipeline_T2600/local_sample_normalized.npy"),
         kTol);
  auto song = Stitch(*plan, *segments);
  ASSERT_TRUE(song.ok());

  // The final concatenation is the round trip of the local samples, in window order.
  const std::vector<float> golden_local =
      LoadNpy("golden/pipeline_T2600/local_sample_normalized.npy").ToFloat();
  const auto round_trip = [&](std::vector<float> rows) {
    ToOutputMotion(model.normalizer(), rows.data(), static_cast<int64_t>(rows.size() / kD));
    return rows;
  };
  Report("round trip of the golden local sample", round_trip(golden_local).data(),
         LoadNpy("golden/pipeline_T2600/final_concat.npy"), 1e-5);
  const double local_delta = std::max(
      1e-7, Compare(local.data(), golden_local.data(), static_cast<int64_t>(golden_local.size()))
                .max_abs_err);
  ExpectConditionedClose("final concat", song->data(),
                         LoadNpy("golden/pipeline_T2600/final_concat.npy"),
                         Sensitivity(round_trip, golden_local, local_delta), kTol);
}

// bf16 GEMMs on the same golden run: the final motion against the official fp32 output and
// against our fp32 run (README "Exactness", bf16 rows; held by kBf16MotionTol).
TEST(PipelineGolden, T2600Bf16FinalMotionWithinStatedError) {
  GenerateOptions o;
  o.mode = CompatMode::kOfficial;
  o.seed = 51;
  o.generator = random::NoiseGenerator::kCtrNorm1;
  o.genre = *ParseGenre("Popping", 16, "genre");
  o.local_sampler.soft = 1.0f;
  o.threads = 0;
  const std::vector<float> F = pipeline_testing::MusicRows(0, 2600);
  std::vector<float> motion[2];
  for (const nn::ops::Precision p : {nn::ops::Precision::kFp32, nn::ops::Precision::kBf16}) {
    auto model = pipeline_testing::TinyModel(p);
    ASSERT_TRUE(model.ok()) << model.status().ToString();
    auto r = Generate(**model, F.data(), 2600, 35, o);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    motion[p == nn::ops::Precision::kBf16] = r->motion;
  }
  const NpyArray golden = LoadNpy("golden/pipeline_T2600/final_concat.npy");
  ASSERT_EQ(static_cast<int64_t>(motion[1].size()), golden.num_elements());
  const auto vs_golden = Compare(motion[1].data(), golden.data<float>(), golden.num_elements());
  const auto vs_fp32 =
      Compare(motion[1].data(), motion[0].data(), static_cast<int64_t>(motion[0].size()));
  std::printf("[ observed ] bf16 final motion: max |err| vs official %.3g, vs our fp32 %.3g\n",
              vs_golden.max_abs_err, vs_fp32.max_abs_err);
  EXPECT_LT(vs_golden.max_abs_err, kBf16MotionTol);
  EXPECT_LT(vs_fp32.max_abs_err, kBf16MotionTol);
  EXPECT_GT(vs_fp32.max_abs_err, 0.0) << "bf16 run equals fp32: bf16 not in use";
}

}  // namespace
}  // namespace lodge::pipeline
