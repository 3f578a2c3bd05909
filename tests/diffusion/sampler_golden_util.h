// Shared fixture and helpers of the sampler golden tests: the samplers with the real (tiny)
// networks against the official runs, noise replayed with ctrnorm-1 (golden README "Sampler
// goldens"): global DDIM, local DDIM soft 1.0 and 0.5, local DDPM. Tolerance: max |err| <= 1e-4 on
// the per-step x0 and the final sample (golden README, "Tolerances"), and on the output files
// with the round trip's measured conditioning allowed for (ExpectOutputFilesClose); the observed
// errors are printed.
#ifndef LODGE_TESTS_DIFFUSION_SAMPLER_GOLDEN_UTIL_H_
#define LODGE_TESTS_DIFFUSION_SAMPLER_GOLDEN_UTIL_H_

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "common/diffusion/lodge_denoisers.h"
#include "common/diffusion/sampler.h"
#include "common/pipeline/constraints.h"
#include "common/pipeline/global_stage.h"
#include "common/pipeline/model.h"
#include "tests/pipeline/tiny_model.h"
#include "tests/util/conditioning.h"
#include "tests/util/test_util.h"

namespace lodge::diffusion {

using ::lodge::testing::AbsolutelyClose;
using ::lodge::testing::Compare;
using ::lodge::testing::LoadNpy;
inline constexpr double kTol = 1e-4;
inline constexpr int kC = 139;
inline constexpr int kSavedSteps[] = {0, 7, 14, 21, 28, 35, 42, 49};  // the x0_steps_* slice

class SamplerGolden : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto m = pipeline_testing::TinyModel();
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    model_ = new std::shared_ptr<const pipeline::LodgeModel>(*m);
  }
  static void TearDownTestSuite() { delete model_; }
  const pipeline::LodgeModel& model() { return **model_; }
  static std::shared_ptr<const pipeline::LodgeModel>* model_;
};
inline std::shared_ptr<const pipeline::LodgeModel>* SamplerGolden::model_ = nullptr;

// The official output files of a sample (`rows` x 139: unnormalize + 6D round trip) against the
// golden files, with the round trip's conditioning at the golden sample accounted for
// (tests/util/conditioning.h); the probe size is this sample's observed error.
inline void ExpectOutputFilesClose(const std::string& what, const pipeline::Normalizer& normalizer,
                                   const std::vector<float>& sample, const float* golden_sample,
                                   const float* golden_files, int rows) {
  const int64_t n = static_cast<int64_t>(rows) * kC;
  const std::vector<float> golden(golden_sample, golden_sample + n);
  const double delta = std::max(1e-7, Compare(sample.data(), golden.data(), n).max_abs_err);
  const auto round_trip = [&](std::vector<float> x) {
    pipeline::ToOutputMotion(normalizer, x.data(), rows);
    return x;
  };
  ::lodge::testing::ExpectConditionedClose(what, round_trip(sample).data(), golden_files, n,
                                           ::lodge::testing::Sensitivity(round_trip, golden, delta),
                                           kTol);
}

inline void Report(const char* what, double max_abs_err) {
  std::printf("[ observed ] %s: max |err| = %.3g\n", what, max_abs_err);
}

// The golden constraint in compact form (hard rows 0-3, 252-255; soft the other masked rows).
inline Constraint GoldenConstraint(const NpyArray& value, const NpyArray& mask, int b) {
  Constraint c;
  c.frames = 256;
  c.channels = kC;
  c.value.assign(value.data<float>() + b * 256 * kC, value.data<float>() + (b + 1) * 256 * kC);
  const uint8_t* m = mask.data<uint8_t>() + b * 256 * kC;
  for (int r = 0; r < 256; ++r) {
    bool any = false;
    for (int d = 0; d < kC; ++d) any = any || m[r * kC + d];
    if (!any) continue;
    (r < 4 || r >= 252 ? c.mask.hard_rows : c.mask.soft_rows).push_back(r);
  }
  for (int d = 0; d < kC; ++d)
    if (m[d]) c.mask.dims.push_back(d);
  const std::vector<uint8_t> dense = DenseMask(c.mask, 256, kC);
  EXPECT_TRUE(std::equal(dense.begin(), dense.end(), m)) << "golden mask is not rows x dims";
  return c;
}

struct LocalRun {
  std::vector<float> out[2];
  double worst_x0 = 0, worst_final = 0;
};

inline LocalRun RunLocal(const pipeline::LodgeModel& model, const SamplerOptions& o, uint64_t seed,
                         const std::function<void(int b, const StepInfo&)>& per_step) {
  const NpyArray cond = LoadNpy("golden/sampler_local_ddim_soft1/cond.npy");
  const NpyArray genre = LoadNpy("golden/sampler_local_ddim_soft1/genre.npy");
  const NpyArray value = LoadNpy("golden/sampler_local_ddim_soft1/value.npy");
  const NpyArray mask = LoadNpy("golden/sampler_local_ddim_soft1/mask_uint8.npy");
  LocalDenoiser net(model.local_net(), 256);
  Sampler sampler(256, kC, model.config().local.style_dim);
  LocalRun run;
  for (int b = 0; b < 2; ++b) {
    net.SetWindow(cond.data<float>() + b * 256 * 35, static_cast<int>(genre.data<int64_t>()[b]));
    const Constraint c = GoldenConstraint(value, mask, b);
    run.out[b].resize(256 * kC);
    const Status s = sampler.Run(model.local_schedule(), net, o, &c,
                                 {seed, 0, b, 2, random::NoiseGenerator::kCtrNorm1},
                                 run.out[b].data(), [&](const StepInfo& i) {
                                   if (per_step) per_step(b, i);
                                   return true;
                                 });
    EXPECT_TRUE(s.ok()) << s.ToString();
  }
  return run;
}

// Both windows of a local run against the golden final sample (2 x 256 x 139) and, when
// out_files is given, the golden output files: the worst max |err| of the samples.
inline double ExpectLocalFinalClose(const std::string& what, const pipeline::Normalizer& normalizer,
                                    const LocalRun& run, const NpyArray& final_sample,
                                    const NpyArray* out_files) {
  double worst = 0;
  for (int b = 0; b < 2; ++b) {
    const float* want = final_sample.data<float>() + b * 256 * kC;
    EXPECT_TRUE(AbsolutelyClose(what + " sample row " + std::to_string(b), run.out[b].data(), want,
                                {256, kC}, kTol));
    worst = std::max(worst, Compare(run.out[b].data(), want, 256 * kC).max_abs_err);
    if (out_files == nullptr) continue;
    ExpectOutputFilesClose(what + " output file row " + std::to_string(b), normalizer, run.out[b],
                           want, out_files->data<float>() + b * 256 * kC, 256);
  }
  return worst;
}

}  // namespace lodge::diffusion

#endif  // LODGE_TESTS_DIFFUSION_SAMPLER_GOLDEN_UTIL_H_
