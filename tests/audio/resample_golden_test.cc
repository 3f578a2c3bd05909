// Golden tests of decoding and of the resampy 0.3.1 resampler against librosa 0.7.2's own
// load() of the full 44.1 kHz song (golden/features/fullsong): decode must be bit-exact (the
// golden is libsndfile 1.2.0's float decode), and so should resampling be (README: achievable);
// the observed maximum error is printed either way and the test tolerates 1e-6 absolute.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "common/audio/audio_file.h"
#include "common/audio/resample.h"
#include "common/base/sha256.h"
#include "tests/util/test_util.h"

namespace lodge::audio {
namespace {

constexpr char kSong[] = "golden/features/fullsong/revelation/revelation.ogg";
constexpr char kDir[] = "golden/features/fullsong/revelation/";

// Max |a-b| and the number of differing samples.
struct Diff {
  double max_abs = 0;
  int64_t n_diff = 0;
};
Diff DiffOf(const float* a, const float* b, int64_t n) {
  Diff d;
  for (int64_t i = 0; i < n; ++i) {
    const double e = std::fabs(static_cast<double>(a[i]) - b[i]);
    if (!(e <= d.max_abs)) d.max_abs = std::isnan(e) ? INFINITY : e;
    if (a[i] != b[i]) ++d.n_diff;
  }
  return d;
}

const MonoAudio& Native() {
  static const MonoAudio native = [] {
    auto r = DecodeMono(testing::TestDataPath(kSong));
    LODGE_CHECK(r.ok(), "%s", r.status().ToString().c_str());
    return *std::move(r);
  }();
  return native;
}

TEST(DecodeGolden, OggDecodesBitExactToLibrosaNativeMono) {
  const MonoAudio& y = Native();
  EXPECT_EQ(y.sample_rate, 44100);
  ASSERT_EQ(y.samples.size(), 3427200u);
  // summary.json native_mono: float64 sum and sum of squares of the whole mono signal.
  double sum = 0, sum_sq = 0;
  for (float v : y.samples) {
    sum += v;
    sum_sq += static_cast<double>(v) * v;
  }
  EXPECT_NEAR(sum, -6490.396743524038, 1e-7);
  EXPECT_NEAR(sum_sq, 45119.89383884631, 1e-7);
  const NpyArray head = testing::LoadNpy(std::string(kDir) + "y_native_head.npy");
  const NpyArray tail = testing::LoadNpy(std::string(kDir) + "y_native_tail.npy");
  ASSERT_EQ(head.num_elements(), 44100);
  ASSERT_EQ(tail.num_elements(), 44100);
  EXPECT_EQ(DiffOf(y.samples.data(), head.data<float>(), 44100).n_diff, 0);
  EXPECT_EQ(DiffOf(y.samples.data() + 3383100, tail.data<float>(), 44100).n_diff, 0);
}

TEST(DecodeGolden, ParallelDecodeIsBitIdentical) {
  auto seq = DecodeFile(testing::TestDataPath(kSong));
  ASSERT_TRUE(seq.ok());
  for (int threads : {2, 3, 7}) {
    DecodeOptions o;
    o.num_threads = threads;
    auto par = DecodeFile(testing::TestDataPath(kSong), o);
    ASSERT_TRUE(par.ok()) << par.status().ToString();
    EXPECT_EQ(par->samples, seq->samples) << threads << " threads";
  }
}

TEST(DecodeGolden, VorbisIsNotClipped) {
  auto stereo = DecodeFile(testing::TestDataPath(kSong));
  ASSERT_TRUE(stereo.ok()) << stereo.status().ToString();
  EXPECT_EQ(stereo->channels, 2);
  int over = 0;
  float peak = 0;
  for (float v : stereo->samples) {
    over += std::fabs(v) > 1.0f;
    peak = std::max(peak, std::fabs(v));
  }
  EXPECT_EQ(over, 25);  // summary.json native_mono.n_channel_samples_abs_gt_1
  EXPECT_NEAR(peak, 1.0438148975372314, 1e-7);
}

TEST(ResampleGolden, KaiserBestTo15360MatchesLibrosaLoad) {
  ResampleOptions opt;
  opt.num_threads = 2;
  auto y =
      LibrosaResample(Native().samples.data(), Native().samples.size(), 44100, 15360, false, opt);
  ASSERT_TRUE(y.ok()) << y.status().ToString();
  const NpyArray ref = testing::LoadNpy(std::string(kDir) + "y_15360.npy");
  ASSERT_EQ(static_cast<int64_t>(y->size()), ref.num_elements());  // ceil(N * ratio) = 1193692
  EXPECT_EQ(y->back(), 0.0f);  // librosa's fix_length zero pad (resampy gives floor = 1193691)
  const Diff d = DiffOf(y->data(), ref.data<float>(), ref.num_elements());
  std::printf(
      "[resample 44100->15360 kaiser_best] max |dy| = %.3g, differing samples = %lld of %lld\n",
      d.max_abs, static_cast<long long>(d.n_diff), static_cast<long long>(ref.num_elements()));
  EXPECT_LE(d.max_abs, 1e-6);
  EXPECT_EQ(Sha256Hex(y->data(), y->size() * sizeof(float)),
            "b7a0a93bb975af44738fe4c513833530420d1463a8d778dbb239c247c20567ff")
      << "not bit-exact (max |dy| " << d.max_abs << ", " << d.n_diff << " samples differ)";
}

TEST(ResampleGolden, KaiserBestTo22050MatchesLibrosaDefaultLoad) {
  ResampleOptions opt;
  opt.num_threads = 2;
  auto y =
      LibrosaResample(Native().samples.data(), Native().samples.size(), 44100, 22050, false, opt);
  ASSERT_TRUE(y.ok()) << y.status().ToString();
  ASSERT_EQ(y->size(), 1713600u);
  // Full signal: sha256 of golden y_22050.npy's float32 data (6.9 MB, not copied); three 3 s
  // slices (start, middle, end) are stored for a readable error.
  const NpyArray slices = testing::LoadNpy(std::string(kDir) + "y_22050_slices.npy");
  ASSERT_EQ(slices.shape, (std::vector<int64_t>{3, 66150}));
  const int64_t starts[3] = {0, 823725, 1647450};
  double worst = 0;
  for (int s = 0; s < 3; ++s) {
    const Diff d = DiffOf(y->data() + starts[s], slices.data<float>() + s * 66150, 66150);
    worst = std::max(worst, d.max_abs);
  }
  std::printf("[resample 44100->22050 kaiser_best] max |dy| on the slices = %.3g\n", worst);
  EXPECT_LE(worst, 1e-6);
  EXPECT_EQ(Sha256Hex(y->data(), y->size() * sizeof(float)),
            "3a08f9fa5ad3527664f9d0f54af4315f2f85c0daacb454aee5e3e17aef2fb2bb");
}

TEST(ResampleGolden, ThreadCountDoesNotChangeTheResult) {
  const std::vector<float>& x = Native().samples;
  const int64_t n = 200000;
  ResampleOptions one, four;
  four.num_threads = 4;
  auto a = ResampyResample(x.data(), n, 44100, 15360, one);
  auto b = ResampyResample(x.data(), n, 44100, 15360, four);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(*a, *b);
}

}  // namespace
}  // namespace lodge::audio
