#include "common/random/philox.h"

#include <cmath>
#include <numbers>

namespace lodge::random {
namespace {

// Random123 philox4x32 constants.
constexpr uint32_t kPhiloxM0 = 0xD2511F53u;
constexpr uint32_t kPhiloxM1 = 0xCD9E8D57u;
constexpr uint32_t kPhiloxW0 = 0x9E3779B9u;  // golden ratio
constexpr uint32_t kPhiloxW1 = 0xBB67AE85u;  // sqrt(3) - 1
constexpr int kPhiloxRounds = 10;
constexpr double kTwoPow32 = 4294967296.0;

inline void MulHiLo(uint32_t a, uint32_t b, uint32_t* hi, uint32_t* lo) {
  const uint64_t p = static_cast<uint64_t>(a) * b;
  *hi = static_cast<uint32_t>(p >> 32);
  *lo = static_cast<uint32_t>(p);
}

std::array<uint32_t, 4> Block(uint64_t seed, uint64_t invocation, uint64_t stream, uint64_t block) {
  return Philox4x32({static_cast<uint32_t>(block), static_cast<uint32_t>(block >> 32),
                     static_cast<uint32_t>(stream), static_cast<uint32_t>(invocation)},
                    {static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32)});
}

// Box-Muller on two uniform 32-bit words; u1 in (0, 1] avoids log(0).
inline void BoxMuller(uint32_t a, uint32_t b, float* z0, float* z1) {
  const double u1 = (static_cast<double>(a) + 1.0) / kTwoPow32;
  const double u2 = (static_cast<double>(b) + 0.5) / kTwoPow32;
  const double r = std::sqrt(-2.0 * std::log(u1));
  const double phi = 2.0 * std::numbers::pi * u2;
  *z0 = static_cast<float>(r * std::cos(phi));
  *z1 = static_cast<float>(r * std::sin(phi));
}

inline std::array<float, 4> NormalBlock(uint64_t seed, uint64_t invocation, uint64_t stream,
                                        uint64_t block) {
  const auto w = Block(seed, invocation, stream, block);
  std::array<float, 4> z;
  BoxMuller(w[0], w[1], &z[0], &z[1]);
  BoxMuller(w[2], w[3], &z[2], &z[3]);
  return z;
}

}  // namespace

std::array<uint32_t, 4> Philox4x32(std::array<uint32_t, 4> c, std::array<uint32_t, 2> k) {
  for (int round = 0; round < kPhiloxRounds; ++round) {
    if (round > 0) {
      k[0] += kPhiloxW0;
      k[1] += kPhiloxW1;
    }
    uint32_t hi0, lo0, hi1, lo1;
    MulHiLo(kPhiloxM0, c[0], &hi0, &lo0);
    MulHiLo(kPhiloxM1, c[2], &hi1, &lo1);
    c = {hi1 ^ c[1] ^ k[0], lo1, hi0 ^ c[3] ^ k[1], lo0};
  }
  return c;
}

float PhiloxNormal(uint64_t seed, uint64_t invocation, uint64_t stream, uint64_t g) {
  return NormalBlock(seed, invocation, stream, g / 4)[g % 4];
}

void PhiloxNormalFill(uint64_t seed, uint64_t invocation, uint64_t stream, uint64_t offset,
                      int64_t n, float* out) {
  int64_t i = 0;
  while (i < n) {
    const uint64_t g = offset + static_cast<uint64_t>(i);
    const auto z = NormalBlock(seed, invocation, stream, g / 4);
    for (uint64_t lane = g % 4; lane < 4 && i < n; ++lane, ++i) out[i] = z[lane];
  }
}

}  // namespace lodge::random
