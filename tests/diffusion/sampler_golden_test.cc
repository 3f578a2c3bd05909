// Global DDIM and local DDIM (soft 1.0, 0.5) with the tiny networks against the official runs,
// noise replayed with ctrnorm-1; tolerance max |err| <= 1e-4 (golden README "Tolerances").
#include "tests/diffusion/sampler_golden_util.h"

namespace lodge::diffusion {
namespace {

TEST_F(SamplerGolden, GlobalDdimMatchesTheOfficialRun) {
  const int L = 104, B = 2;
  const NpyArray xT = LoadNpy("golden/sampler_global_ddim/x_T.npy");
  const NpyArray x0s = LoadNpy("golden/sampler_global_ddim/x0_per_step_b0.npy");  // all 50 steps
  const NpyArray final_ = LoadNpy("golden/sampler_global_ddim/sample_normalized.npy");
  const NpyArray out_files = LoadNpy("golden/sampler_global_ddim/output_files.npy");
  GlobalDenoiser net(model().global_net(), L);
  Sampler sampler(L, kC, 0);
  const int offsets[B] = {0, 1024};
  double worst_x0 = 0, worst_final = 0;
  for (int b = 0; b < B; ++b) {
    const std::vector<float> music = pipeline_testing::MusicRows(offsets[b], offsets[b] + 1024);
    net.SetMusic(music.data());
    const random::NoiseKey key{21, 0, b, B, random::NoiseGenerator::kCtrNorm1};
    std::vector<float> out(L * kC);
    int saved = 0;
    auto obs = [&](const StepInfo& s) {
      if (s.step == 0) {
        EXPECT_TRUE(std::equal(s.x_in, s.x_in + L * kC, xT.data<float>() + b * L * kC))
            << "x_T row " << b;
      }
      if (b == 0) {
        const float* want = x0s.data<float>() + s.step * L * kC;
        EXPECT_TRUE(
            AbsolutelyClose("global x0 step " + std::to_string(s.step), s.x0, want, {L, kC}, kTol));
        worst_x0 = std::max(worst_x0, Compare(s.x0, want, L * kC).max_abs_err);
        ++saved;
      }
      return true;
    };
    ASSERT_TRUE(sampler
                    .Run(model().global_schedule(), net, pipeline::GlobalSamplerOptions(), nullptr,
                         key, out.data(), obs)
                    .ok());
    EXPECT_EQ(saved, b == 0 ? 50 : 0);
    EXPECT_TRUE(AbsolutelyClose("global sample row " + std::to_string(b), out.data(),
                                final_.data<float>() + b * L * kC, {L, kC}, kTol));
    worst_final = std::max(
        worst_final, Compare(out.data(), final_.data<float>() + b * L * kC, L * kC).max_abs_err);
    ExpectOutputFilesClose("global output file row " + std::to_string(b), model().normalizer(), out,
                           final_.data<float>() + b * L * kC, out_files.data<float>() + b * L * kC,
                           L);
  }
  Report("global DDIM x0 per step", worst_x0);
  Report("global DDIM final", worst_final);
}

TEST_F(SamplerGolden, LocalDdimSoft1MatchesTheOfficialRun) {
  const NpyArray x0s =
      LoadNpy("golden/sampler_local_ddim_soft1/x0_steps_0_7_14_21_28_35_42_49_b0.npy");
  const NpyArray final_ = LoadNpy("golden/sampler_local_ddim_soft1/sample_normalized.npy");
  const NpyArray out_files = LoadNpy("golden/sampler_local_ddim_soft1/output_files.npy");
  double worst_x0 = 0;
  int saved = 0;
  LocalRun run = RunLocal(model(), SamplerOptions(), 31, [&](int b, const StepInfo& s) {
    if (b == 0 && saved < 8 && s.step == kSavedSteps[saved]) {
      const float* want = x0s.data<float>() + saved * 256 * kC;
      EXPECT_TRUE(
          AbsolutelyClose("local x0 step " + std::to_string(s.step), s.x0, want, {256, kC}, kTol));
      worst_x0 = std::max(worst_x0, Compare(s.x0, want, 256 * kC).max_abs_err);
      ++saved;
    }
  });
  EXPECT_EQ(saved, 8);
  const double worst =
      ExpectLocalFinalClose("local", model().normalizer(), run, final_, &out_files);
  Report("local DDIM soft 1 x0 per step", worst_x0);
  Report("local DDIM soft 1 final", worst);
}

TEST_F(SamplerGolden, LocalDdimSoftHalfMatchesTheOfficialRun) {
  const NpyArray final_ = LoadNpy("golden/sampler_local_ddim_soft0.5/sample_normalized.npy");
  SamplerOptions o;
  o.soft = 0.5f;
  LocalRun run = RunLocal(model(), o, 31, nullptr);
  const double worst =
      ExpectLocalFinalClose("local soft 0.5", model().normalizer(), run, final_, nullptr);
  Report("local DDIM soft 0.5 final", worst);
}

}  // namespace
}  // namespace lodge::diffusion
