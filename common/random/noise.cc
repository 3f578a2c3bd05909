#include "common/random/noise.h"

#include "common/random/ctrnorm.h"
#include "common/random/philox.h"

namespace lodge::random {

StatusOr<NoiseGenerator> ParseNoiseGenerator(const std::string& text, const std::string& flag) {
  if (text == "default" || text == "philox") return NoiseGenerator::kPhilox;
  if (text == "ctrnorm1" || text == "ctrnorm-1") return NoiseGenerator::kCtrNorm1;
  return InvalidArgumentError(flag + ": unknown noise generator '" + text +
                              "' (expected default|philox|ctrnorm1)");
}

const char* NoiseGeneratorName(NoiseGenerator generator) {
  return generator == NoiseGenerator::kCtrNorm1 ? "ctrnorm1" : "philox";
}

void FillStream(NoiseGenerator generator, uint64_t seed, uint64_t invocation, NoiseStream stream,
                uint64_t offset, int64_t n, float* out) {
  const auto s = static_cast<uint64_t>(stream);
  if (generator == NoiseGenerator::kCtrNorm1) {
    CtrNorm1Fill(seed, invocation, s, offset, n, out);
  } else {
    PhiloxNormalFill(seed, invocation, s, offset, n, out);
  }
}

void FillNoise(const NoiseKey& key, NoiseStream stream, int64_t call, int64_t count, float* out) {
  LODGE_CHECK(key.batch_size > 0 && key.batch_index >= 0 && key.batch_index < key.batch_size,
              "noise key batch_index %lld outside batch_size %lld",
              static_cast<long long>(key.batch_index), static_cast<long long>(key.batch_size));
  LODGE_CHECK(call >= 0 && count >= 0, "negative noise call or count");
  const uint64_t row = static_cast<uint64_t>(call) * static_cast<uint64_t>(key.batch_size) +
                       static_cast<uint64_t>(key.batch_index);
  FillStream(key.generator, key.seed, key.invocation, stream, row * static_cast<uint64_t>(count),
             count, out);
}

}  // namespace lodge::random
