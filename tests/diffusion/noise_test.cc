// Noise generators: ctrnorm-1 against the golden README test vectors and the sha256 of whole
// golden noise streams (manifest.json noise.streams), Philox4x32-10 against the Random123 known
// answers, and the batch-row addressing of FillNoise.
#include "common/random/noise.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "common/base/sha256.h"
#include "common/random/ctrnorm.h"
#include "common/random/philox.h"

namespace lodge::random {
namespace {

TEST(CtrNorm1, MatchesReadmeTestVectors) {
  // ../shared/golden/README.md, "Noise": test vectors (also printed by ctrnorm.py).
  const double expected[] = {1.0059809684753418, 0.08620357513427734, 1.2203340530395508,
                             0.838280200958252,  1.1300630569458008,  0.8367223739624023,
                             1.6571922302246094, -0.19075918197631836};
  for (int g = 0; g < 8; ++g)
    EXPECT_EQ(CtrNorm1(1234, 0, 0, g), static_cast<float>(expected[g])) << g;
  const double expected2[] = {2.7225327491760254, 0.06741142272949219, -0.7996377944946289};
  for (int g = 0; g < 3; ++g)
    EXPECT_EQ(CtrNorm1(51, 1, 2, 1000 + g), static_cast<float>(expected2[g]));
}

std::string StreamSha(NoiseGenerator gen, uint64_t seed, uint64_t inv, NoiseStream s, int64_t n) {
  std::vector<float> v(static_cast<size_t>(n));
  FillStream(gen, seed, inv, s, 0, n, v.data());
  return Sha256Hex(v.data(), v.size() * sizeof(float));
}

TEST(CtrNorm1, WholeGoldenStreamsHaveManifestSha256) {
  // manifest.json samplers.*.noise.streams / pipelines.pipeline_T2600.noise.streams.
  struct Row {
    uint64_t seed, inv;
    NoiseStream stream;
    int64_t n;
    const char* sha;
  };
  const Row rows[] = {
      {21, 0, NoiseStream::kInitial, 28912,
       "ef062164accdfc6515dabe47fdf9c2e4c9832358851df5122d453aa544534e7b"},
      {21, 0, NoiseStream::kStep, 1416688,
       "676c21d1b4b2d8532ac3f68f9dffb6ed92784205130da70f45c7b005cbd0b25e"},
      {31, 0, NoiseStream::kStyle, 51200,
       "a667871c00e6b6654e7cb220517d068b23aa4d99a5acf090262e68d4c603380e"},
      {41, 0, NoiseStream::kInitial, 71168,
       "9574da0d2ea5ebf6a1a3b4131db020a371d1ee99ac88dfd941a3186214ba0ae1"},
      {51, 1, NoiseStream::kInitial, 355840,
       "3d554a04b2525f8a7fa66a9a21bafab84fce7b99904d5a0e5b6febaa3422d27d"},
      {51, 1, NoiseStream::kStyle, 256000,
       "cf2f3e0d0e4be8c13d9287f9f7314f105c038597b0c936d1ed80d69cb719b422"},
  };
  for (const Row& r : rows)
    EXPECT_EQ(StreamSha(NoiseGenerator::kCtrNorm1, r.seed, r.inv, r.stream, r.n), r.sha)
        << "seed " << r.seed << " invocation " << r.inv << " stream " << static_cast<int>(r.stream);
}

TEST(Philox4x32, MatchesRandom123KnownAnswers) {
  // Random123 kat_vectors, philox4x32 10 rounds.
  EXPECT_EQ(Philox4x32({0, 0, 0, 0}, {0, 0}),
            (std::array<uint32_t, 4>{0x6627e8d5u, 0xe169c58du, 0xbc57ac4cu, 0x9b00dbd8u}));
  EXPECT_EQ(
      Philox4x32({0xffffffffu, 0xffffffffu, 0xffffffffu, 0xffffffffu}, {0xffffffffu, 0xffffffffu}),
      (std::array<uint32_t, 4>{0x408f276du, 0x41c83b0eu, 0xa20bc7c6u, 0x6d5451fdu}));
  EXPECT_EQ(
      Philox4x32({0x243f6a88u, 0x85a308d3u, 0x13198a2eu, 0x03707344u}, {0xa4093822u, 0x299f31d0u}),
      (std::array<uint32_t, 4>{0xd16cfe09u, 0x94fdccebu, 0x5001e420u, 0x24126ea1u}));
}

TEST(PhiloxNormal, IsAStandardGaussian) {
  const int64_t n = 400000;
  std::vector<float> v(n);
  PhiloxNormalFill(7, 1, 1, 12345, n, v.data());
  double sum = 0, sq = 0, quart = 0;
  int64_t beyond3 = 0;
  for (float x : v) {
    sum += x;
    sq += double(x) * x;
    quart += double(x) * x * x * x;
    beyond3 += std::abs(x) > 3;
  }
  const double mean = sum / n, var = sq / n - mean * mean;
  EXPECT_NEAR(mean, 0.0, 0.01);
  EXPECT_NEAR(var, 1.0, 0.01);
  EXPECT_NEAR(quart / n, 3.0, 0.06);  // Gaussian kurtosis (Irwin-Hall(12) would give 2.9)
  EXPECT_NEAR(double(beyond3) / n, 0.0027, 0.0006);
}

TEST(PhiloxNormal, AnyOffsetIsAddressable) {
  std::vector<float> all(64), part(23);
  PhiloxNormalFill(99, 3, 2, 0, 64, all.data());
  PhiloxNormalFill(99, 3, 2, 17, 23, part.data());
  for (int i = 0; i < 23; ++i) EXPECT_EQ(part[i], all[17 + i]);
  for (int i = 0; i < 64; ++i) EXPECT_EQ(PhiloxNormal(99, 3, 2, i), all[i]);
  // Streams, invocations and seeds are independent sequences.
  EXPECT_NE(PhiloxNormal(99, 3, 1, 0), all[0]);
  EXPECT_NE(PhiloxNormal(99, 2, 2, 0), all[0]);
  EXPECT_NE(PhiloxNormal(98, 3, 2, 0), all[0]);
}

TEST(FillNoise, BatchRowIsTheSliceOfTheBatchedDraw) {
  for (NoiseGenerator gen : {NoiseGenerator::kPhilox, NoiseGenerator::kCtrNorm1}) {
    const int64_t batch = 3, count = 10, call = 2;
    std::vector<float> batched(batch * count);
    // Call 2 of a stream of (3, 10) draws starts at value 2*3*10.
    FillStream(gen, 5, 1, NoiseStream::kStep, call * batch * count, batch * count, batched.data());
    for (int64_t b = 0; b < batch; ++b) {
      std::vector<float> row(count);
      FillNoise({5, 1, b, batch, gen}, NoiseStream::kStep, call, count, row.data());
      for (int64_t j = 0; j < count; ++j) EXPECT_EQ(row[j], batched[b * count + j]);
    }
  }
}

TEST(NoiseGenerator, ParsesFlagValues) {
  EXPECT_EQ(*ParseNoiseGenerator("default", "--noise"), NoiseGenerator::kPhilox);
  EXPECT_EQ(*ParseNoiseGenerator("ctrnorm1", "--noise"), NoiseGenerator::kCtrNorm1);
  auto bad = ParseNoiseGenerator("mt19937", "--noise");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("--noise"), std::string::npos);
}

}  // namespace
}  // namespace lodge::random
