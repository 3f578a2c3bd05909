#include "common/random/ctrnorm.h"

namespace lodge::random {
namespace {

// SplitMix64 finalizer (golden README, "Noise").
inline uint64_t Mix64(uint64_t z) {
  z ^= z >> 30;
  z *= 0xBF58476D1CE4E5B9ull;
  z ^= z >> 27;
  z *= 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

constexpr uint64_t kGolden = 0x9E3779B97F4A7C15ull;  // 2^64 / phi
constexpr uint64_t kField = (1ull << 21) - 1;        // three 21-bit fields per 64-bit word
constexpr int64_t kFieldCount = 12;                  // Irwin-Hall order
constexpr double kScale = 4194304.0;                 // 2^22

inline uint64_t StreamKey(uint64_t seed, uint64_t invocation, uint64_t stream) {
  return Mix64(Mix64(seed) + kGolden * (1 + 4 * invocation + stream));
}

inline float ValueForKey(uint64_t key, uint64_t g) {
  int64_t s = 0;
  for (uint64_t k = 0; k < 4; ++k) {
    const uint64_t w = Mix64(key + kGolden * (4 * g + k + 1));
    s += static_cast<int64_t>(w & kField) + static_cast<int64_t>((w >> 21) & kField) +
         static_cast<int64_t>((w >> 42) & kField);
  }
  // (2S + 12 - 12 * 2^21) / 2^22 is exact in float64; one rounding to float32.
  return static_cast<float>(
      static_cast<double>(2 * s + kFieldCount - kFieldCount * (int64_t{1} << 21)) / kScale);
}

}  // namespace

float CtrNorm1(uint64_t seed, uint64_t invocation, uint64_t stream, uint64_t g) {
  return ValueForKey(StreamKey(seed, invocation, stream), g);
}

void CtrNorm1Fill(uint64_t seed, uint64_t invocation, uint64_t stream, uint64_t offset, int64_t n,
                  float* out) {
  const uint64_t key = StreamKey(seed, invocation, stream);
  for (int64_t i = 0; i < n; ++i) out[i] = ValueForKey(key, offset + static_cast<uint64_t>(i));
}

}  // namespace lodge::random
