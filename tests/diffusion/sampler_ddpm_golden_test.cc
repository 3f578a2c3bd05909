// Local DDPM (1000 steps x 2 passes x 2 windows, inpaint_soft_loop) with the tiny network against
// the official run; label heavy (about 2 CPU-minutes here).
#include "tests/diffusion/sampler_golden_util.h"

namespace lodge::diffusion {
namespace {

TEST_F(SamplerGolden, LocalDdpmMatchesTheOfficialRun) {
  const NpyArray final_ = LoadNpy("golden/sampler_local_ddpm_soft1/sample_normalized.npy");
  const NpyArray out_files = LoadNpy("golden/sampler_local_ddpm_soft1/output_files.npy");
  const NpyArray x_in = LoadNpy("golden/sampler_local_ddpm_soft1/ddpm_x_in_b0.npy");
  const NpyArray x_start = LoadNpy("golden/sampler_local_ddpm_soft1/ddpm_x_start_b0.npy");
  const std::map<int, int> saved = {
      {999, 0}, {998, 1}, {100, 2}, {99, 3}, {0, 4}};  // ddpm_steps_saved
  SamplerOptions o;
  o.kind = SamplerKind::kDdpm;
  o.guidance = GuidanceSchedule::kDdpmClip;
  double worst_in = 0, worst_x0 = 0;
  int seen = 0;
  LocalRun run = RunLocal(model(), o, 41, [&](int b, const StepInfo& s) {
    auto it = saved.find(s.t);
    if (b != 0 || it == saved.end()) return;
    ++seen;
    const int j = it->second;
    EXPECT_TRUE(AbsolutelyClose("DDPM x_in t=" + std::to_string(s.t), s.x_in,
                                x_in.data<float>() + j * 256 * kC, {256, kC}, kTol));
    EXPECT_TRUE(AbsolutelyClose("DDPM x_start t=" + std::to_string(s.t), s.x0,
                                x_start.data<float>() + j * 256 * kC, {256, kC}, kTol));
    worst_in = std::max(worst_in,
                        Compare(s.x_in, x_in.data<float>() + j * 256 * kC, 256 * kC).max_abs_err);
    worst_x0 = std::max(worst_x0,
                        Compare(s.x0, x_start.data<float>() + j * 256 * kC, 256 * kC).max_abs_err);
  });
  EXPECT_EQ(seen, 5);
  const double worst = ExpectLocalFinalClose("DDPM", model().normalizer(), run, final_, &out_files);
  Report("DDPM x_in at saved steps", worst_in);
  Report("DDPM x_start at saved steps", worst_x0);
  Report("DDPM final", worst);
}

}  // namespace
}  // namespace lodge::diffusion
