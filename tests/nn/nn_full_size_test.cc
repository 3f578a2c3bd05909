// Full-size preset (label heavy): a `lodge convert --random --preset full` bundle
// (bundle::WriteRandomBundle, the same code path) opens, both networks load with the released
// dims (spec §2.2-2.4) and run Forward passes (first calls included) without heap allocations.
#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <random>
#include <string>

#include "common/base/tensor.h"
#include "common/bundle/bundle.h"
#include "common/bundle/config.h"
#include "common/convert/random_bundle.h"
#include "common/nn/models/global_decoder.h"
#include "common/nn/models/local_decoder.h"
#include "tests/nn/malloc_counter.h"
#include "tests/util/test_util.h"

namespace lodge::nn {
namespace {

MatrixRM RandomMatrix(int rows, int cols, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  MatrixRM m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = u(rng);
  return m;
}

TEST(FullSizePreset, RandomFullBundleLoadsAndRuns) {
  const std::string path = lodge::testing::ScratchDir() + "/full.safetensors";
  ASSERT_TRUE(bundle::WriteRandomBundle(path, bundle::PresetConfig(bundle::Preset::kFull), 3).ok());
  auto opened = bundle::Bundle::Open(path);
  ASSERT_TRUE(opened.ok()) << opened.status().ToString();
  std::shared_ptr<const bundle::Bundle> b = *opened;

  auto global = GlobalDecoder::Load(b);
  ASSERT_TRUE(global.ok()) << global.status().ToString();
  auto local = LocalDecoder::Load(b);
  ASSERT_TRUE(local.ok()) << local.status().ToString();
  b.reset();  // the decoders keep the bundle alive
  EXPECT_EQ((*global)->config().latent_dim, 512);
  EXPECT_EQ((*global)->config().num_layers, 8);
  EXPECT_EQ((*local)->config().num_layers, 9);
  EXPECT_EQ((*local)->config().seq_len, 256);

  {  // Local window: 256 frames, uncond + cond.
    const LocalDecoder& net = **local;
    const auto& c = net.config();
    const MatrixRM x = RandomMatrix(256, c.nfeats, 1);
    const MatrixRM music = RandomMatrix(c.seq_len, c.cond_dim, 2);
    const MatrixRM z = RandomMatrix(2, c.style_dim, 3);
    const MusicContext ctx = net.EncodeMusic(ConstMatrixMap(music.data(), c.seq_len, c.cond_dim));
    DecoderScratch s = net.NewScratch(256);
    MatrixRM unc(256, c.nfeats), cond(256, c.nfeats);
    const ConstMatrixMap xv(x.data(), 256, c.nfeats);
    net.Forward(xv, 999, nullptr, 15, z.data(), s, MatrixMap(unc.data(), 256, c.nfeats));
    net.Forward(xv, 999, &ctx, 15, z.data(), s, MatrixMap(cond.data(), 256, c.nfeats));
    long mallocs = 0;  // buffer allocations after the first (primitive-creating) pair
    {
      const int64_t calls = s.gemm_library_calls();
      nn_testing::MallocCounter counter;
      net.Forward(xv, 499, nullptr, 15, z.data(), s, MatrixMap(unc.data(), 256, c.nfeats));
      net.Forward(xv, 499, &ctx, 15, z.data() + c.style_dim, s,
                  MatrixMap(cond.data(), 256, c.nfeats));
      mallocs = counter.large_beyond_library(s.gemm_library_calls() - calls);
    }
    EXPECT_EQ(mallocs, 0);
    EXPECT_TRUE(unc.allFinite() && cond.allFinite());
    EXPECT_GT((unc - cond).cwiseAbs().maxCoeff(), 0.0f);
  }
  {  // Global window: 104 frames.
    const GlobalDecoder& net = **global;
    const auto& c = net.config();
    const MatrixRM x = RandomMatrix(104, c.nfeats, 4);
    const MatrixRM music = RandomMatrix(c.seq_len, c.cond_dim, 5);
    const MusicContext ctx = net.EncodeMusic(ConstMatrixMap(music.data(), c.seq_len, c.cond_dim));
    DecoderScratch s = net.NewScratch(104);
    MatrixRM unc(104, c.nfeats), cond(104, c.nfeats);
    const ConstMatrixMap xv(x.data(), 104, c.nfeats);
    net.Forward(xv, 999, nullptr, s, MatrixMap(unc.data(), 104, c.nfeats));
    long mallocs = 0;  // buffer allocations after the first (primitive-creating) pass
    {
      const int64_t calls = s.gemm_library_calls();
      nn_testing::MallocCounter counter;
      net.Forward(xv, 499, nullptr, s, MatrixMap(unc.data(), 104, c.nfeats));
      net.Forward(xv, 499, &ctx, s, MatrixMap(cond.data(), 104, c.nfeats));
      mallocs = counter.large_beyond_library(s.gemm_library_calls() - calls);
    }
    EXPECT_EQ(mallocs, 0);
    EXPECT_TRUE(unc.allFinite() && cond.allFinite());
    EXPECT_GT((unc - cond).cwiseAbs().maxCoeff(), 0.0f);
  }
  global = StatusOr<std::shared_ptr<const GlobalDecoder>>(InternalError("released"));
  local = StatusOr<std::shared_ptr<const LocalDecoder>>(InternalError("released"));
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace lodge::nn
