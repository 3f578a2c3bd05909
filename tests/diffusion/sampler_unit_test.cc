// Unit tests of the samplers' update rule, pasting, soft threshold, guidance and noise layout,
// with a fake network (the golden tests with the real networks are in sampler_golden_test.cc).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "common/diffusion/sampler.h"
#include "common/random/noise.h"

namespace lodge::diffusion {
namespace {

constexpr int kFrames = 16, kChannels = 5, kStyle = 3;

// A cosine schedule of 1000 steps (spec §2.5), computed here only to have plausible tables.
DiffusionSchedule CosineSchedule() {
  DiffusionSchedule s;
  const int n = 1000;
  s.num_timesteps = n;
  auto abar = [](double k) {
    const double v = std::cos((k / 1000.0 + 0.008) / 1.008 * M_PI / 2);
    return v * v;
  };
  double prev = 1.0;
  std::vector<double> ac(n), acp(n);
  for (int i = 0; i < n; ++i) {
    const double beta = std::min(1.0 - abar(i + 1) / abar(i), 0.999);
    acp[i] = prev;
    prev *= 1.0 - beta;
    ac[i] = prev;
    const double var = beta * (1 - acp[i]) / (1 - ac[i]);
    s.alphas_cumprod.push_back(float(ac[i]));
    s.sqrt_alphas_cumprod.push_back(float(std::sqrt(ac[i])));
    s.sqrt_one_minus_alphas_cumprod.push_back(float(std::sqrt(1 - ac[i])));
    s.sqrt_recip_alphas_cumprod.push_back(float(std::sqrt(1 / ac[i])));
    s.sqrt_recipm1_alphas_cumprod.push_back(float(std::sqrt(1 / ac[i] - 1)));
    s.posterior_mean_coef1.push_back(float(beta * std::sqrt(acp[i]) / (1 - ac[i])));
    s.posterior_mean_coef2.push_back(float((1 - acp[i]) * std::sqrt(1 - beta) / (1 - ac[i])));
    s.posterior_log_variance_clipped.push_back(float(std::log(std::max(var, 1e-20))));
  }
  // log variance at 0 is clipped in the official code to posterior_variance[1]'s log; any finite
  // value works here.
  return s;
}

// x0 = 0.5 tanh(x_t) + 0.3 (cond) + 0.01 t/1000 + 0.1 style[0]: depends on every input.
class FakeDenoiser : public Denoiser {
 public:
  explicit FakeDenoiser(int style) : style_(style) {}
  int frames() const override { return kFrames; }
  int channels() const override { return kChannels; }
  int style_dim() const override { return style_; }
  void Predict(const float* x, int t, bool conditional, const float* z, float* out) override {
    ++calls;
    for (int i = 0; i < kFrames * kChannels; ++i)
      out[i] = 0.5f * std::tanh(x[i]) + (conditional ? 0.3f * std::sin(float(i)) : 0.0f) +
               0.01f * t / 1000.0f + (z ? 0.1f * z[i % style_] : 0.0f);
  }
  int calls = 0;

 private:
  int style_;
};

Constraint MakeConstraint() {
  Constraint c;
  c.frames = kFrames;
  c.channels = kChannels;
  c.value.resize(kFrames * kChannels);
  for (size_t i = 0; i < c.value.size(); ++i) c.value[i] = 0.9f * std::cos(float(i));
  c.mask.hard_rows = {0, 1, 14, 15};
  c.mask.soft_rows = {5, 6, 9};
  c.mask.dims = {0, 1, 3, 4};
  return c;
}

TEST(DdimTimesteps, AreTheOfficialList) {
  const auto t = DdimTimesteps(50, 1000);
  ASSERT_EQ(t.size(), 51u);
  for (int k = 0; k < 50; ++k) EXPECT_EQ(t[k], 999 - 20 * k);
  EXPECT_EQ(t[50], -1);
}

TEST(GuidanceWeight, LocalRampAndGlobalConstantMatchManifestChecks) {
  SamplerOptions o;
  o.guidance = GuidanceSchedule::kRamp;
  // manifest.json checks.ddim_t_and_guidance_weight_local: [999, 0.0], [979, 0.0816...], ...,
  // [519, 1.959...], [499, 2.0].
  EXPECT_EQ(GuidanceWeight(o, 0, 50, 999, 1000), 0.0f);
  EXPECT_EQ(GuidanceWeight(o, 1, 50, 979, 1000), float(0.08163265306122448));
  EXPECT_EQ(GuidanceWeight(o, 24, 50, 519, 1000), float(1.9591836734693877));
  EXPECT_EQ(GuidanceWeight(o, 25, 50, 499, 1000), 2.0f);
  EXPECT_EQ(GuidanceWeight(o, 49, 50, 19, 1000), 2.0f);
  o.guidance = GuidanceSchedule::kConstant;
  EXPECT_EQ(GuidanceWeight(o, 0, 50, 999, 1000), 2.0f);
  o.guidance = GuidanceSchedule::kDdpmClip;
  EXPECT_EQ(GuidanceWeight(o, 899, 1000, 100, 1000), 2.0f);
  EXPECT_EQ(GuidanceWeight(o, 900, 1000, 99, 1000), 1.0f);
}

// Collects x_in and x0 of every step.
struct Trace {
  std::vector<std::vector<float>> x_in, x0;
  std::vector<int> t;
  std::vector<float> w;
  StepObserver Observer() {
    return [this](const StepInfo& s) {
      x_in.emplace_back(s.x_in, s.x_in + kFrames * kChannels);
      x0.emplace_back(s.x0, s.x0 + kFrames * kChannels);
      t.push_back(s.t);
      w.push_back(s.weight);
      return true;
    };
  }
};

bool RowsPasted(const std::vector<float>& x, const Constraint& c,
                const std::vector<int32_t>& rows) {
  for (int32_t r : rows)
    for (int32_t d : c.mask.dims)
      if (x[r * kChannels + d] != c.value[r * kChannels + d]) return false;
  return true;
}

TEST(DdimSampler, StartsFromNoisePastesAfterEveryUpdateAndReturnsTheLastX0Unpasted) {
  const auto sched = CosineSchedule();
  FakeDenoiser net(kStyle);
  Sampler sampler(kFrames, kChannels, kStyle);
  SamplerOptions o;  // local defaults: ramp, soft 1
  const Constraint c = MakeConstraint();
  const random::NoiseKey key{7, 1, 0, 1, random::NoiseGenerator::kCtrNorm1};
  std::vector<float> out(kFrames * kChannels);
  Trace tr;
  ASSERT_TRUE(sampler.Run(sched, net, o, &c, key, out.data(), tr.Observer()).ok());
  ASSERT_EQ(tr.x_in.size(), 50u);
  std::vector<float> xT(kFrames * kChannels);
  random::FillNoise(key, random::NoiseStream::kInitial, 0, xT.size(), xT.data());
  EXPECT_EQ(tr.x_in[0], xT);  // nothing pasted before the first call
  EXPECT_FALSE(RowsPasted(tr.x_in[0], c, c.mask.hard_rows));
  for (int k = 1; k < 50; ++k) {
    EXPECT_TRUE(RowsPasted(tr.x_in[k], c, c.mask.hard_rows)) << k;
    EXPECT_TRUE(RowsPasted(tr.x_in[k], c, c.mask.soft_rows)) << k;  // soft 1: every step
  }
  EXPECT_EQ(out, tr.x0[49]);  // the t = 19 x0, not pasted
  EXPECT_FALSE(RowsPasted(out, c, c.mask.hard_rows));
  EXPECT_EQ(net.calls, 99);  // step 0 has w = 0: the conditional pass is skipped
  EXPECT_EQ(tr.w[0], 0.0f);
  for (float v : out) EXPECT_LE(std::abs(v), 1.0f);
}

TEST(DdimSampler, SoftZeroSkipsOnlyTheSoftPasteAfterT39) {
  const auto sched = CosineSchedule();
  FakeDenoiser net(kStyle);
  Sampler sampler(kFrames, kChannels, kStyle);
  SamplerOptions o;
  o.soft = 0.0f;  // threshold 50 timesteps: the update of t = 39 is not soft-pasted
  const Constraint c = MakeConstraint();
  std::vector<float> out(kFrames * kChannels);
  Trace tr;
  ASSERT_TRUE(sampler.Run(sched, net, o, &c, {7, 1, 0, 1}, out.data(), tr.Observer()).ok());
  for (int k = 1; k < 49; ++k) EXPECT_TRUE(RowsPasted(tr.x_in[k], c, c.mask.soft_rows)) << k;
  EXPECT_FALSE(RowsPasted(tr.x_in[49], c, c.mask.soft_rows));
  EXPECT_TRUE(RowsPasted(tr.x_in[49], c, c.mask.hard_rows));
}

TEST(DdimSampler, PinnedRowsArePastedIntoTheOutput) {
  const auto sched = CosineSchedule();
  FakeDenoiser net(kStyle);
  Sampler sampler(kFrames, kChannels, kStyle);
  Constraint c = MakeConstraint();
  c.mask.pinned_rows = {1, 14};
  std::vector<float> out(kFrames * kChannels);
  ASSERT_TRUE(sampler.Run(sched, net, SamplerOptions(), &c, {7, 1, 0, 1}, out.data()).ok());
  EXPECT_TRUE(RowsPasted(out, c, {1, 14}));
  EXPECT_FALSE(RowsPasted(out, c, {0}));
  EXPECT_FALSE(RowsPasted(out, c, c.mask.soft_rows));
  c.mask.pinned_rows = {2};  // not a hard row
  EXPECT_EQ(sampler.Run(sched, net, SamplerOptions(), &c, {7, 1, 0, 1}, out.data()).code(),
            StatusCode::kInvalidArgument);
}

// The official batched update for a batch of B windows, written with the dense 0/1 mask and
// (B, L, C) draws as diffusion.py does; row b must equal the window sampled alone.
TEST(DdimSampler, WindowAloneEqualsItsRowOfTheOfficialBatchedFormula) {
  const auto sched = CosineSchedule();
  const int B = 3, n = kFrames * kChannels;
  const Constraint c = MakeConstraint();
  std::vector<uint8_t> mask = DenseMask(c.mask, kFrames, kChannels);
  std::vector<float> x(B * n), z(B * n), x0(B * n), unc(n), cnd(n), style(B * kStyle * 2);
  const uint64_t seed = 11, inv = 1;
  const auto gen = random::NoiseGenerator::kCtrNorm1;
  random::FillStream(gen, seed, inv, random::NoiseStream::kInitial, 0, B * n, x.data());
  const auto times = DdimTimesteps(50, 1000);
  SamplerOptions o;
  FakeDenoiser ref(kStyle);
  for (int k = 0; k < 50; ++k) {
    const int t = times[k], tn = times[k + 1];
    const float w = GuidanceWeight(o, k, 50, t, 1000);
    std::vector<float> zu(B * kStyle), zc(B * kStyle);
    random::FillStream(gen, seed, inv, random::NoiseStream::kStyle, 2 * k * B * kStyle, B * kStyle,
                       zu.data());
    random::FillStream(gen, seed, inv, random::NoiseStream::kStyle, (2 * k + 1) * B * kStyle,
                       B * kStyle, zc.data());
    for (int b = 0; b < B; ++b) {
      ref.Predict(&x[b * n], t, false, &zu[b * kStyle], unc.data());
      ref.Predict(&x[b * n], t, true, &zc[b * kStyle], cnd.data());
      for (int i = 0; i < n; ++i)
        x0[b * n + i] = std::clamp(unc[i] + (cnd[i] - unc[i]) * w, -1.0f, 1.0f);
    }
    if (tn < 0) {
      x = x0;
      break;
    }
    const float a = sched.alphas_cumprod[t], an = sched.alphas_cumprod[tn];
    const float sigma = std::sqrt((1 - a / an) * (1 - an) / (1 - a));
    const float cc = std::sqrt(1 - an - sigma * sigma);
    random::FillStream(gen, seed, inv, random::NoiseStream::kStep, k * B * n, B * n, z.data());
    for (int i = 0; i < B * n; ++i) {
      const float eps = (sched.sqrt_recip_alphas_cumprod[t] * x[i] - x0[i]) /
                        sched.sqrt_recipm1_alphas_cumprod[t];
      x[i] = x0[i] * std::sqrt(an) + cc * eps + sigma * z[i];
      const float m = mask[i % n];
      x[i] = c.value[i % n] * m + (1.0f - m) * x[i];
    }
  }
  for (int b = 0; b < B; ++b) {
    FakeDenoiser net(kStyle);
    Sampler sampler(kFrames, kChannels, kStyle);
    std::vector<float> out(n);
    ASSERT_TRUE(sampler.Run(sched, net, o, &c, {seed, inv, b, B, gen}, out.data()).ok());
    for (int i = 0; i < n; ++i) ASSERT_EQ(out[i], x[b * n + i]) << "row " << b << " element " << i;
  }
}

TEST(DdpmSampler, HardRowsCleanEveryStepSoftRowsNoisedAndNoNoiseAtTheLastStep) {
  const auto sched = CosineSchedule();
  FakeDenoiser net(kStyle);
  Sampler sampler(kFrames, kChannels, kStyle);
  SamplerOptions o;
  o.kind = SamplerKind::kDdpm;
  o.guidance = GuidanceSchedule::kDdpmClip;
  const Constraint c = MakeConstraint();
  const random::NoiseKey key{3, 0, 1, 2, random::NoiseGenerator::kPhilox};
  std::vector<float> out(kFrames * kChannels);
  Trace tr;
  ASSERT_TRUE(sampler.Run(sched, net, o, &c, key, out.data(), tr.Observer()).ok());
  ASSERT_EQ(tr.x_in.size(), 1000u);
  EXPECT_EQ(tr.w[899], 2.0f);
  EXPECT_EQ(tr.w[900], 1.0f);
  // After step i = 999 the soft rows hold q_sample(value, 998).
  std::vector<float> q(kFrames * kChannels);
  random::FillNoise(key, random::NoiseStream::kQSample, 0, q.size(), q.data());
  for (int32_t r : c.mask.soft_rows)
    for (int32_t d : c.mask.dims) {
      const int i = r * kChannels + d;
      EXPECT_EQ(tr.x_in[1][i], sched.sqrt_alphas_cumprod[998] * c.value[i] +
                                   sched.sqrt_one_minus_alphas_cumprod[998] * q[i]);
    }
  for (int k = 1; k < 1000; ++k) ASSERT_TRUE(RowsPasted(tr.x_in[k], c, c.mask.hard_rows)) << k;
  EXPECT_TRUE(RowsPasted(out, c, c.mask.hard_rows));  // DDPM output contains the hard cues
  // Last step (t = 0): x = coef1 x0 + coef2 x, no noise; hard rows pasted after.
  for (int i = 0; i < kFrames * kChannels; ++i) {
    const int r = i / kChannels;
    if (r == 0 || r == 1 || r == 14 || r == 15) continue;
    EXPECT_EQ(out[i], sched.posterior_mean_coef1[0] * tr.x0[999][i] +
                          sched.posterior_mean_coef2[0] * tr.x_in[999][i]);
  }
}

TEST(DdimSampler, AnyStepCountGivesAFiniteSample) {
  // With few steps a/a' falls below float32 resolution at t = 999 and 1 - a' - sigma^2 rounds
  // negative; the sample must stay finite.
  const auto sched = CosineSchedule();
  for (int steps : {1, 2, 3, 4, 7, 13, 50, 100}) {
    FakeDenoiser net(kStyle);
    Sampler sampler(kFrames, kChannels, kStyle);
    SamplerOptions o;
    o.steps = steps;
    const Constraint c = MakeConstraint();
    std::vector<float> out(kFrames * kChannels);
    bool finite = true;
    ASSERT_TRUE(sampler
                    .Run(sched, net, o, &c, {5, 1, 0, 1}, out.data(),
                         [&](const StepInfo& s) {
                           for (int i = 0; i < kFrames * kChannels; ++i)
                             finite = finite && std::isfinite(s.x_in[i]);
                           return true;
                         })
                    .ok());
    for (float v : out) finite = finite && std::isfinite(v);
    EXPECT_TRUE(finite) << steps << " steps";
  }
}

TEST(Sampler, ObserverCancels) {
  const auto sched = CosineSchedule();
  FakeDenoiser net(0);
  Sampler sampler(kFrames, kChannels, 0);
  SamplerOptions o;
  o.guidance = GuidanceSchedule::kConstant;
  std::vector<float> out(kFrames * kChannels);
  const Status s = sampler.Run(sched, net, o, nullptr, {1, 0, 0, 1}, out.data(),
                               [](const StepInfo& i) { return i.step < 3; });
  EXPECT_EQ(s.code(), StatusCode::kCancelled);
}

TEST(Sampler, RejectsBadOptionsAndConstraints) {
  const auto sched = CosineSchedule();
  FakeDenoiser net(kStyle);
  Sampler sampler(kFrames, kChannels, kStyle);
  std::vector<float> out(kFrames * kChannels);
  SamplerOptions o;
  o.soft = 1.5f;
  EXPECT_EQ(sampler.Run(sched, net, o, nullptr, {}, out.data()).code(),
            StatusCode::kInvalidArgument);
  o = SamplerOptions();
  o.steps = 0;
  EXPECT_EQ(sampler.Run(sched, net, o, nullptr, {}, out.data()).code(),
            StatusCode::kInvalidArgument);
  Constraint c = MakeConstraint();
  c.mask.soft_rows.push_back(1);  // unsorted and overlapping a hard row
  EXPECT_EQ(sampler.Run(sched, net, SamplerOptions(), &c, {}, out.data()).code(),
            StatusCode::kInvalidArgument);
  c = MakeConstraint();
  c.value[0] = NAN;
  EXPECT_EQ(sampler.Run(sched, net, SamplerOptions(), &c, {}, out.data()).code(),
            StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace lodge::diffusion
