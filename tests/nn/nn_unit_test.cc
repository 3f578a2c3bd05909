// Unit tests of lodge_nn on random tiny bundles (bundle::MakeRandomBundle, the tiny preset):
// loading errors, step-invariant caches, scratch reuse, and no heap allocation per Forward.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <iterator>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "common/base/tensor.h"
#include "common/bundle/config.h"
#include "common/convert/random_bundle.h"
#include "common/nn/models/global_decoder.h"
#include "common/nn/models/local_decoder.h"
#include "tests/nn/malloc_counter.h"
#include "tests/nn/memory_bundle.h"

namespace lodge::nn {
namespace {

std::shared_ptr<nn_testing::MemoryBundle> RandomTiny(uint64_t seed = 7) {
  auto b = nn_testing::MemoryBundleFromContents(
      bundle::MakeRandomBundle(bundle::PresetConfig(bundle::Preset::kTiny), seed));
  EXPECT_TRUE(b.ok()) << b.status().ToString();
  return b.ok() ? *b : nullptr;
}

MatrixRM RandomMatrix(int rows, int cols, uint64_t seed, float scale = 1.0f) {
  std::mt19937 rng(static_cast<uint32_t>(seed));
  std::uniform_real_distribution<float> u(-scale, scale);
  MatrixRM m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = u(rng);
  return m;
}

ConstMatrixMap CView(const MatrixRM& m) { return ConstMatrixMap(m.data(), m.rows(), m.cols()); }
MatrixMap View(MatrixRM& m) { return MatrixMap(m.data(), m.rows(), m.cols()); }

TEST(DecoderLoad, MissingTensorIsAnErrorNamingIt) {
  auto b = RandomTiny();
  ASSERT_NE(b, nullptr);
  b->Remove("local.seqTransDecoder.stack.8.film2.block.1.weight");
  EXPECT_TRUE(GlobalDecoder::Load(*b).ok());
  auto local = LocalDecoder::Load(*b);
  ASSERT_FALSE(local.ok());
  EXPECT_NE(local.status().message().find("local.seqTransDecoder.stack.8.film2.block.1.weight"),
            std::string::npos)
      << local.status().ToString();
}

TEST(DecoderLoad, MisShapedTensorIsAnErrorNamingIt) {
  auto b = RandomTiny();
  ASSERT_NE(b, nullptr);
  b->Add("global.final_layer.weight", {138, 64}, std::vector<float>(138 * 64, 0.0f));
  auto global = GlobalDecoder::Load(*b);
  ASSERT_FALSE(global.ok());
  EXPECT_NE(global.status().message().find("global.final_layer.weight"), std::string::npos)
      << global.status().ToString();
}

TEST(DecoderLoad, BadConfigIsAnErrorNamingTheField) {
  bundle::BundleConfig config = bundle::PresetConfig(bundle::Preset::kTiny);
  config.global.num_heads = 3;  // 64 is not a multiple of 3
  nn_testing::MemoryBundle b(config);
  auto global = GlobalDecoder::Load(b);
  ASSERT_FALSE(global.ok());
  EXPECT_NE(global.status().message().find("global.num_heads"), std::string::npos)
      << global.status().ToString();
}

TEST(DecoderLoad, SharedPtrOverloadKeepsTheBundleAlive) {
  auto b = RandomTiny();
  ASSERT_NE(b, nullptr);
  std::weak_ptr<const bundle::Bundle> weak = b;
  auto decoder = GlobalDecoder::Load(std::shared_ptr<const bundle::Bundle>(std::move(b)));
  ASSERT_TRUE(decoder.ok()) << decoder.status().ToString();
  EXPECT_FALSE(weak.expired());
  decoder = StatusOr<std::shared_ptr<const GlobalDecoder>>(InternalError("drop"));
  EXPECT_TRUE(weak.expired());
}

class LocalDecoderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    bundle_ = RandomTiny();
    ASSERT_NE(bundle_, nullptr);
    auto d = LocalDecoder::Load(*bundle_);
    ASSERT_TRUE(d.ok()) << d.status().ToString();
    net_ = *d;
    const auto& c = net_->config();
    rows_ = c.seq_len;
    x_ = RandomMatrix(rows_, c.nfeats, 1, 1.2f);
    music_ = RandomMatrix(c.seq_len, c.cond_dim, 2, 3.0f);
    music2_ = RandomMatrix(c.seq_len, c.cond_dim, 3, 3.0f);
    z_ = RandomMatrix(1, c.style_dim, 4);
  }
  MatrixRM Run(const MusicContext* ctx, DecoderScratch& s, int t = 499, int genre = 5) const {
    MatrixRM out(rows_, net_->config().nfeats);
    net_->Forward(CView(x_), t, ctx, genre, z_.data(), s, View(out));
    return out;
  }

  std::shared_ptr<nn_testing::MemoryBundle> bundle_;
  std::shared_ptr<const LocalDecoder> net_;
  int rows_ = 0;
  MatrixRM x_, music_, music2_, z_;
};

TEST_F(LocalDecoderTest, ScratchReuseGivesIdenticalResults) {
  const MusicContext ctx = net_->EncodeMusic(CView(music_));
  const MusicContext ctx2 = net_->EncodeMusic(CView(music2_));
  DecoderScratch s = net_->NewScratch(rows_);
  const MatrixRM first = Run(&ctx, s);
  const MatrixRM other = Run(&ctx2, s, 19, 11);  // a different window in between
  const MatrixRM uncond = Run(nullptr, s);
  const MatrixRM again = Run(&ctx, s);
  EXPECT_TRUE((first.array() == again.array()).all());
  EXPECT_FALSE((first.array() == other.array()).all());
  EXPECT_FALSE((first.array() == uncond.array()).all());
  EXPECT_TRUE(first.allFinite());
  DecoderScratch fresh = net_->NewScratch(rows_);
  EXPECT_TRUE((Run(&ctx, fresh).array() == first.array()).all());
}

// A window's intra-op threads split GEMM tiles and attention heads with fixed boundaries: the
// output is bit-identical for any thread count.
TEST_F(LocalDecoderTest, ThreadCountDoesNotChangeTheOutput) {
  const MusicContext ctx = net_->EncodeMusic(CView(music_));
  DecoderScratch s1 = net_->NewScratch(rows_, 1);
  const MatrixRM ref_c = Run(&ctx, s1), ref_u = Run(nullptr, s1);
  for (int threads : {2, 3, 4}) {
    DecoderScratch s = net_->NewScratch(rows_, threads);
    EXPECT_TRUE((Run(&ctx, s).array() == ref_c.array()).all()) << threads << " threads";
    EXPECT_TRUE((Run(nullptr, s).array() == ref_u.array()).all()) << threads << " threads";
  }
}

// The step cache (PrepareSteps) holds the time tokens and FiLM vectors of (t, context) pairs,
// computed as one batch: a prepared pass agrees with an unprepared one to rounding, is
// thread-count invariant, allocates nothing, and a (t, context) not prepared (another window's
// context, another t) takes the unprepared path bit for bit.
TEST_F(LocalDecoderTest, PreparedStepsMatchUnpreparedAndStayThreadInvariant) {
  const MusicContext ctx = net_->EncodeMusic(CView(music_));
  const MusicContext ctx2 = net_->EncodeMusic(CView(music2_));
  DecoderScratch plain = net_->NewScratch(rows_, 1);
  const MatrixRM ref_c = Run(&ctx, plain), ref_u = Run(nullptr, plain);
  const MatrixRM ref_other = Run(&ctx2, plain), ref_t = Run(&ctx, plain, 19);
  MatrixRM first_c, first_u;
  for (int threads : {1, 3}) {
    DecoderScratch s = net_->NewScratch(rows_, threads);
    net_->PrepareSteps({999, 499, 259}, {nullptr, &ctx}, s);
    // Not prepared: the unprepared path (this also creates the pass's GEMM primitives).
    EXPECT_TRUE((Run(&ctx2, s).array() == ref_other.array()).all()) << "unprepared context";
    MatrixRM c, u;
    {
      const int64_t calls = s.gemm_library_calls();
      nn_testing::MallocCounter counter;
      c = Run(&ctx, s);
      u = Run(nullptr, s);
      const long beyond = counter.large_beyond_library(s.gemm_library_calls() - calls);
      EXPECT_LE(beyond, 2) << threads << " threads";  // the two results
    }
    const double scale = ref_c.cwiseAbs().maxCoeff();
    EXPECT_LE((c - ref_c).cwiseAbs().maxCoeff(), 1e-5 * scale) << threads << " threads";
    EXPECT_LE((u - ref_u).cwiseAbs().maxCoeff(), 1e-5 * scale) << threads << " threads";
    if (first_c.size() == 0) {
      first_c = c;
      first_u = u;
    }
    EXPECT_TRUE((c.array() == first_c.array()).all()) << threads << " threads";
    EXPECT_TRUE((u.array() == first_u.array()).all()) << threads << " threads";
    EXPECT_TRUE((Run(&ctx, s, 19).array() == ref_t.array()).all()) << "unprepared t";
  }
}

TEST_F(LocalDecoderTest, UnconditionalPassIsTheNullContext) {
  DecoderScratch s = net_->NewScratch(rows_);
  const MatrixRM a = Run(nullptr, s);
  const MatrixRM b = Run(&net_->null_context(), s);
  EXPECT_TRUE((a.array() == b.array()).all());
}

TEST_F(LocalDecoderTest, GenreAndStyleNoiseChangeTheOutput) {
  const MusicContext ctx = net_->EncodeMusic(CView(music_));
  DecoderScratch s = net_->NewScratch(rows_);
  const MatrixRM g5 = Run(&ctx, s, 499, 5);
  const MatrixRM g6 = Run(&ctx, s, 499, 6);
  EXPECT_GT((g5 - g6).cwiseAbs().maxCoeff(), 0.0f);
  z_(0, 0) += 1.0f;
  const MatrixRM z2 = Run(&ctx, s, 499, 5);
  EXPECT_GT((g5 - z2).cwiseAbs().maxCoeff(), 0.0f);
}

// The counter itself must see allocations, or the no-allocation tests could not fail.
TEST(MallocCounter, SeesEigenOperatorNewAndAlignedAllocations) {
  long eigen = 0, vec = 0;
  {
    nn_testing::MallocCounter counter;
    MatrixRM m(64, 64);
    m.setZero();
    eigen = counter.count();
  }
  long aligned = 0, aligned_large = 0, large = 0;
  {  // posix_memalign / aligned_alloc: oneDNN's allocations (ops/gemm.h)
    nn_testing::MallocCounter counter;
    void* p = nullptr;
    ASSERT_EQ(posix_memalign(&p, 64, 73984), 0);
    void* volatile q = std::aligned_alloc(64, 4096);  // volatile: the pair is not elided
    aligned = counter.count();
    aligned_large = counter.aligned_large_count();
    large = counter.large_count();
    std::free(q);
    std::free(p);
  }
  EXPECT_EQ(aligned, 2);
  // Under ASan/TSan the counter sees allocations through the sanitizer's hooks, which do not
  // name the entry point (.ci/sanitize's asan stage runs this test).
  if (nn_testing::MallocCounter::SeesEntryPoints()) {
    EXPECT_EQ(aligned_large, 2);
  }
  EXPECT_EQ(large, 2);
  {
    nn_testing::MallocCounter counter;
    std::vector<float> v(1000, 1.0f);
    vec = counter.count() + static_cast<long>(v[0] - 1.0f);
  }
  EXPECT_GE(eigen, 1);
  EXPECT_GE(vec, 1);
}

// A pass whose x_t is bit for bit the previous pass's reuses h and layer 0's self-attention
// (decoder_core.h): the same bits as a fresh scratch, for the cond pass after the uncond one,
// another t, genre, style noise or network copy; a changed x_t (even one element by one ulp)
// is computed afresh.
TEST_F(LocalDecoderTest, SecondPassOnTheSameInputGivesTheBitsOfAFreshScratch) {
  const MusicContext ctx = net_->EncodeMusic(CView(music_));
  const auto& c = net_->config();
  auto fresh = [&](const MatrixRM& x, int t, const MusicContext* m, int genre, const MatrixRM& z) {
    DecoderScratch f = net_->NewScratch(rows_);
    MatrixRM out(rows_, c.nfeats);
    net_->Forward(CView(x), t, m, genre, z.data(), f, View(out));
    return out;
  };
  auto bits_equal = [](const MatrixRM& a, const MatrixRM& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(float) * a.size()) == 0;
  };
  const MatrixRM z2 = RandomMatrix(1, c.style_dim, 9);
  MatrixRM x2 = x_;
  x2(3, 5) = std::nextafter(x2(3, 5), 2.0f);
  DecoderScratch s = net_->NewScratch(rows_, 2);
  MatrixRM out(rows_, c.nfeats);
  struct Pass {
    const MatrixRM* x;
    int t;
    const MusicContext* music;
    int genre;
    const MatrixRM* z;
  };
  const Pass passes[] = {{&x_, 499, nullptr, 5, &z_}, {&x_, 499, &ctx, 5, &z2},
                         {&x_, 259, &ctx, 2, &z_},    {&x2, 259, &ctx, 2, &z_},
                         {&x2, 259, nullptr, 2, &z2}, {&x_, 259, nullptr, 2, &z2}};
  for (size_t i = 0; i < std::size(passes); ++i) {
    const Pass& p = passes[i];
    net_->Forward(CView(*p.x), p.t, p.music, p.genre, p.z->data(), s, View(out));
    EXPECT_TRUE(bits_equal(out, fresh(*p.x, p.t, p.music, p.genre, *p.z))) << "pass " << i;
  }
  // Another copy of the network (other weights) on the same scratch and input: computed afresh.
  auto other_bundle = RandomTiny(99);
  ASSERT_NE(other_bundle, nullptr);
  auto other = LocalDecoder::Load(*other_bundle);
  ASSERT_TRUE(other.ok());
  MatrixRM other_out(rows_, c.nfeats), other_fresh(rows_, c.nfeats);
  (*other)->Forward(CView(x_), 259, nullptr, 2, z2.data(), s, View(other_out));
  DecoderScratch f = (*other)->NewScratch(rows_);
  (*other)->Forward(CView(x_), 259, nullptr, 2, z2.data(), f, View(other_fresh));
  EXPECT_TRUE(bits_equal(other_out, other_fresh));
}

// The first pass creates the GEMM primitives of its shapes; every later pass of the request
// (other t, genre, context) allocates no buffer.
TEST_F(LocalDecoderTest, ForwardAllocatesNoBufferAfterTheFirstPass) {
  const MusicContext ctx = net_->EncodeMusic(CView(music_));
  DecoderScratch s = net_->NewScratch(rows_, 2);
  MatrixRM out(rows_, net_->config().nfeats);
  net_->Forward(CView(x_), 999, nullptr, 1, z_.data(), s, View(out));
  net_->Forward(CView(x_), 999, &ctx, 1, z_.data(), s, View(out));
  long large = 0, library = 0;
  {
    const int64_t calls = s.gemm_library_calls();
    nn_testing::MallocCounter counter;
    net_->Forward(CView(x_), 979, nullptr, 3, z_.data(), s, View(out));
    net_->Forward(CView(x_), 979, &ctx, 3, z_.data(), s, View(out));
    large = counter.large_beyond_library(s.gemm_library_calls() - calls);
    library = counter.aligned_large_count();
  }
  EXPECT_EQ(large, 0) << "buffer allocations during the second and third Forward pairs";
  RecordProperty("onednn_call_buffers", static_cast<int>(library));
}

// Contract violations (bad shapes, genre out of range) abort with a message naming the problem;
// the pipeline validates user input (genre names, music length) before it reaches Forward.
TEST_F(LocalDecoderTest, ContractViolationsAbortWithAMessage) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  DecoderScratch s = net_->NewScratch(rows_);
  MatrixRM out(rows_, net_->config().nfeats);
  EXPECT_DEATH(net_->Forward(CView(x_), 499, nullptr, 16, z_.data(), s, View(out)),
               "genre 16 not in \\[0, 16\\)");
  EXPECT_DEATH(net_->Forward(CView(x_), 499, nullptr, 2, nullptr, s, View(out)), "style noise");
  const MatrixRM short_music = RandomMatrix(100, net_->config().cond_dim, 8);
  EXPECT_DEATH(net_->EncodeMusic(CView(short_music)), "music is \\(100, 35\\)");
  EXPECT_DEATH(net_->NewScratch(257), "rows 257 not in");
}

TEST(GlobalDecoder, ShorterQueryThanMusicAndNoAllocation) {
  auto b = RandomTiny(11);
  ASSERT_NE(b, nullptr);
  auto d = GlobalDecoder::Load(*b);
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  const GlobalDecoder& net = **d;
  const int rows = 104;  // global_sample_len (spec §1.4)
  const MatrixRM x = RandomMatrix(rows, net.config().nfeats, 5, 1.2f);
  const MatrixRM music = RandomMatrix(net.config().seq_len, net.config().cond_dim, 6, 3.0f);
  const MusicContext ctx = net.EncodeMusic(CView(music));
  DecoderScratch s = net.NewScratch(rows);
  MatrixRM out(rows, net.config().nfeats), unc(rows, net.config().nfeats);
  net.Forward(CView(x), 999, nullptr, s, View(unc));  // creates the GEMM primitives
  long large = 0;
  {
    const int64_t calls = s.gemm_library_calls();
    nn_testing::MallocCounter counter;
    net.Forward(CView(x), 998, nullptr, s, View(unc));
    net.Forward(CView(x), 998, &ctx, s, View(out));
    large = counter.large_beyond_library(s.gemm_library_calls() - calls);
  }
  EXPECT_EQ(large, 0) << "buffer allocations after the first Forward";
  EXPECT_TRUE(out.allFinite() && unc.allFinite());
  EXPECT_GT((out - unc).cwiseAbs().maxCoeff(), 0.0f);
}

}  // namespace
}  // namespace lodge::nn
