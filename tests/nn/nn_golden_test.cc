// Golden tests of the two networks' forward passes against the official code's outputs and named
// intermediates (../shared/golden/README.md, "Forward goldens"; tiny models latent 64, ff 128,
// 4 heads). Tolerance: max |err| / max |ref| <= 1e-5 for every array (the golden README observes
// float32-vs-float64 differences of ~1e-6 relative on these arrays).
#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common/base/check.h"
#include "common/base/tensor.h"
#include "common/nn/models/global_decoder.h"
#include "common/nn/models/local_decoder.h"
#include "common/nn/ops/sinusoidal.h"
#include "tests/nn/tiny_bundle.h"
#include "tests/util/test_util.h"

namespace lodge::nn {
namespace {

constexpr double kRelTol = 1e-5;
constexpr double kRelTolLibmTimeCond = 2e-5;  // only without AVX2 + FMA (below)
// bf16 GEMMs vs the official fp32 outputs (README "Exactness", bf16 row).
constexpr double kBf16RelTol = 1e-2;  // observed <= 5.3e-3
constexpr int kBatch = 2;             // golden batch size

using Captures = std::map<std::string, std::vector<float>>;

// Appends every observed array to captures[name] (rows of the batch are appended in order).
Observer Recorder(Captures& captures) {
  return [&captures](std::string_view name, ConstMatrixMap m) {
    std::vector<float>& v = captures[std::string(name)];
    v.insert(v.end(), m.data(), m.data() + m.size());
  };
}

struct GoldenRun {
  Captures music, uncond, cond;
  std::vector<float> out_uncond, out_cond;
};

void ExpectCapture(const std::string& dir, const std::string& file, const Captures& captures,
                   const std::string& name, const std::string& pass) {
  SCOPED_TRACE(pass + " pass, " + name);
  const NpyArray ref = lodge::testing::LoadNpy(dir + "/" + file + ".npy");
  ASSERT_GT(ref.num_elements(), 0) << file;
  auto it = captures.find(name);
  ASSERT_NE(it, captures.end()) << "intermediate " << name << " was never observed";
  ASSERT_EQ(static_cast<int64_t>(it->second.size()), ref.num_elements())
      << name << ": observed " << it->second.size() << " values, golden " << ref.ShapeString();
  const lodge::testing::CompareResult r =
      lodge::testing::Compare(it->second.data(), ref.data<float>(), ref.num_elements());
  std::printf("  %-8s %-48s rel err %.3g (max|err| %.3g, max|ref| %.3g)\n", pass.c_str(),
              name.c_str(), r.rel_err(), r.max_abs_err, r.max_abs_ref);
  // The golden run's torch used SLEEF for the timestep embedding (an AVX2 machine); a CPU
  // without AVX2 + FMA computes it with libm, as torch's DEFAULT kernels would there, which is
  // 1 ulp off at one frequency: to_time_cond 1.26e-5 relative (ops/sinusoidal.h).
  const bool libm_embedding = ops::DetectTimestepMath() == ops::TimestepMath::kLibm;
  const double tol = libm_embedding && name == "to_time_cond" ? kRelTolLibmTimeCond : kRelTol;
  EXPECT_TRUE(lodge::testing::RelativelyClose(pass + "/" + name, it->second.data(),
                                              ref.data<float>(), ref.shape, tol));
}

void ExpectOutput(const std::string& dir, const std::string& file,
                  const std::vector<float>& actual) {
  const NpyArray ref = lodge::testing::LoadNpy(dir + "/" + file + ".npy");
  ASSERT_EQ(static_cast<int64_t>(actual.size()), ref.num_elements()) << file;
  const lodge::testing::CompareResult r =
      lodge::testing::Compare(actual.data(), ref.data<float>(), ref.num_elements());
  std::printf("  output   %-48s rel err %.3g (max|err| %.3g, max|ref| %.3g)\n", file.c_str(),
              r.rel_err(), r.max_abs_err, r.max_abs_ref);
  EXPECT_TRUE(
      lodge::testing::RelativelyClose(file, actual.data(), ref.data<float>(), ref.shape, kRelTol));
}

// Intermediates equal in both passes (golden shared/), per pass (uncond/, cond/).
const std::vector<std::string>& SharedNames() {
  static const std::vector<std::string> names = {"input_projection",
                                                 "time_mlp",
                                                 "to_time_cond",
                                                 "to_time_tokens",
                                                 "seqTransDecoder.stack.0.self_attn.query_rotated",
                                                 "seqTransDecoder.stack.0.self_attn.out"};
  return names;
}

void CheckAll(const std::string& dir, const GoldenRun& run, bool local) {
  ExpectCapture(dir, "shared/cond_encoder", run.music, "cond_encoder", "music");
  for (const std::string& name : SharedNames()) {
    ExpectCapture(dir, "shared/" + name, run.uncond, name, "uncond");
    ExpectCapture(dir, "shared/" + name, run.cond, name, "cond");
  }
  std::vector<std::string> per_pass = {"non_attn_cond_projection", "norm_cond",
                                       "seqTransDecoder.stack.0", "seqTransDecoder"};
  if (local) {
    for (const char* n : {"mapping", "final_layer", "refine_input_projection1"}) {
      per_pass.push_back(n);
    }
  }
  for (const std::string& name : per_pass) {
    ExpectCapture(dir, "uncond/" + name, run.uncond, name, "uncond");
    ExpectCapture(dir, "cond/" + name, run.cond, name, "cond");
  }
  if (!local) {  // final_layer is the output (an alias in the manifest)
    ExpectCapture(dir, "out_uncond", run.uncond, "final_layer", "uncond");
    ExpectCapture(dir, "out_cond", run.cond, "final_layer", "cond");
  }
  ExpectOutput(dir, "out_uncond", run.out_uncond);
  ExpectOutput(dir, "out_cond", run.out_cond);
}

// The golden global run (both passes of every batch row) with `precision` GEMMs.
GoldenRun RunGlobal(ops::Precision precision) {
  const std::string dir = "golden/forward_global";
  auto bundle = lodge::nn_testing::TinyBundle();
  LODGE_CHECK(bundle.ok(), "%s", bundle.status().ToString().c_str());
  auto decoder = GlobalDecoder::Load(*bundle, precision);
  LODGE_CHECK(decoder.ok(), "%s", decoder.status().ToString().c_str());
  const GlobalDecoder& net = **decoder;
  const NpyArray x = lodge::testing::LoadNpy(dir + "/x_t.npy");
  const NpyArray t = lodge::testing::LoadNpy(dir + "/t.npy");
  const NpyArray music = lodge::testing::LoadNpy(dir + "/cond.npy");
  LODGE_CHECK(x.shape.size() == 3u, "x_t rank");
  const int rows = static_cast<int>(x.shape[1]);
  const int nfeats = static_cast<int>(x.shape[2]);
  const int lc = static_cast<int>(music.shape[1]);
  const int cond_dim = static_cast<int>(music.shape[2]);

  GoldenRun run;
  DecoderScratch scratch = net.NewScratch(rows);
  const Observer music_obs = Recorder(run.music);
  std::vector<float> out(static_cast<size_t>(rows) * nfeats);
  for (int b = 0; b < kBatch; ++b) {
    const ConstMatrixMap xb(x.data<float>() + static_cast<size_t>(b) * rows * nfeats, rows, nfeats);
    const ConstMatrixMap mb(music.data<float>() + static_cast<size_t>(b) * lc * cond_dim, lc,
                            cond_dim);
    const int tb = static_cast<int>(t.data<int64_t>()[b]);
    const MusicContext ctx = net.EncodeMusic(mb, &music_obs);
    scratch.set_observer(Recorder(run.uncond));
    net.Forward(xb, tb, nullptr, scratch, MatrixMap(out.data(), rows, nfeats));
    run.out_uncond.insert(run.out_uncond.end(), out.begin(), out.end());
    scratch.set_observer(Recorder(run.cond));
    net.Forward(xb, tb, &ctx, scratch, MatrixMap(out.data(), rows, nfeats));
    run.out_cond.insert(run.out_cond.end(), out.begin(), out.end());
  }
  return run;
}

// The golden local run with `precision` GEMMs.
GoldenRun RunLocal(ops::Precision precision) {
  const std::string dir = "golden/forward_local";
  auto bundle = lodge::nn_testing::TinyBundle();
  LODGE_CHECK(bundle.ok(), "%s", bundle.status().ToString().c_str());
  auto decoder = LocalDecoder::Load(*bundle, precision);
  LODGE_CHECK(decoder.ok(), "%s", decoder.status().ToString().c_str());
  const LocalDecoder& net = **decoder;
  const NpyArray x = lodge::testing::LoadNpy(dir + "/x_t.npy");
  const NpyArray t = lodge::testing::LoadNpy(dir + "/t.npy");
  const NpyArray music = lodge::testing::LoadNpy(dir + "/cond.npy");
  const NpyArray genre = lodge::testing::LoadNpy(dir + "/genre.npy");
  const NpyArray z_uncond = lodge::testing::LoadNpy(dir + "/z_uncond.npy");
  const NpyArray z_cond = lodge::testing::LoadNpy(dir + "/z_cond.npy");
  LODGE_CHECK(x.shape.size() == 3u, "x_t rank");
  const int rows = static_cast<int>(x.shape[1]);
  const int nfeats = static_cast<int>(x.shape[2]);
  const int lc = static_cast<int>(music.shape[1]);
  const int cond_dim = static_cast<int>(music.shape[2]);
  const int style_dim = static_cast<int>(z_cond.shape[1]);
  LODGE_CHECK(style_dim == net.config().style_dim, "style_dim");

  GoldenRun run;
  DecoderScratch scratch = net.NewScratch(rows);
  const Observer music_obs = Recorder(run.music);
  std::vector<float> out(static_cast<size_t>(rows) * nfeats);
  for (int b = 0; b < kBatch; ++b) {
    const ConstMatrixMap xb(x.data<float>() + static_cast<size_t>(b) * rows * nfeats, rows, nfeats);
    const ConstMatrixMap mb(music.data<float>() + static_cast<size_t>(b) * lc * cond_dim, lc,
                            cond_dim);
    const int tb = static_cast<int>(t.data<int64_t>()[b]);
    const int gb = static_cast<int>(genre.data<int64_t>()[b]);
    const MusicContext ctx = net.EncodeMusic(mb, &music_obs);
    scratch.set_observer(Recorder(run.uncond));
    net.Forward(xb, tb, nullptr, gb, z_uncond.data<float>() + b * style_dim, scratch,
                MatrixMap(out.data(), rows, nfeats));
    run.out_uncond.insert(run.out_uncond.end(), out.begin(), out.end());
    scratch.set_observer(Recorder(run.cond));
    net.Forward(xb, tb, &ctx, gb, z_cond.data<float>() + b * style_dim, scratch,
                MatrixMap(out.data(), rows, nfeats));
    run.out_cond.insert(run.out_cond.end(), out.begin(), out.end());
  }
  return run;
}

TEST(GlobalDecoderGolden, ForwardMatchesOfficialCondAndUncond) {
  CheckAll("golden/forward_global", RunGlobal(ops::Precision::kFp32), /*local=*/false);
}

TEST(LocalDecoderGolden, ForwardMatchesOfficialCondAndUncond) {
  CheckAll("golden/forward_local", RunLocal(ops::Precision::kFp32), /*local=*/true);
}

// bf16 GEMMs (inputs rounded to 8 significant bits, fp32 accumulation) against the official
// fp32 outputs: the error is stated in the README and held here by kBf16RelTol.
void ExpectBf16Close(const std::string& dir, const GoldenRun& run) {
  for (const auto& [file, actual] :
       {std::pair{"out_uncond", &run.out_uncond}, std::pair{"out_cond", &run.out_cond}}) {
    const NpyArray ref = lodge::testing::LoadNpy(dir + "/" + file + ".npy");
    ASSERT_EQ(static_cast<int64_t>(actual->size()), ref.num_elements()) << file;
    const lodge::testing::CompareResult r =
        lodge::testing::Compare(actual->data(), ref.data<float>(), ref.num_elements());
    std::printf("  bf16     %-48s rel err %.3g (max|err| %.3g, max|ref| %.3g)\n", file, r.rel_err(),
                r.max_abs_err, r.max_abs_ref);
    EXPECT_LT(r.rel_err(), kBf16RelTol) << dir << " " << file;
    EXPECT_GT(r.max_abs_err, 0.0) << "bf16 run equals fp32: bf16 not in use";
  }
}

TEST(GlobalDecoderGolden, Bf16ForwardWithinStatedError) {
  ExpectBf16Close("golden/forward_global", RunGlobal(ops::Precision::kBf16));
}

TEST(LocalDecoderGolden, Bf16ForwardWithinStatedError) {
  ExpectBf16Close("golden/forward_local", RunLocal(ops::Precision::kBf16));
}

}  // namespace
}  // namespace lodge::nn
