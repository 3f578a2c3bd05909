// Noise addressing shared by every sampler: which generator, which stream, which window of a
// batched draw. A sampler never holds generator state; each draw is computed from a NoiseKey, a
// stream and the index of the call within that stream (docs/architecture.md, "Noise").
//
// Layout (golden README, "Noise"): the official code makes batched draws of shape (B, ...) per
// call; batch row b of call j of a stream takes the values [(j*B + b)*count, (j*B + b + 1)*count)
// of that stream, count being the per-row size (L*139 for x_T / step / q_sample noise, 256 for
// style noise). A window sampled alone with key {batch_index = b, batch_size = B} therefore draws
// exactly what it would draw inside the official batched call, on any thread or worker.
//
// Thread safety: value types and pure functions.
#ifndef LODGE_COMMON_RANDOM_NOISE_H_
#define LODGE_COMMON_RANDOM_NOISE_H_

#include <cstdint>
#include <string>

#include "common/base/status.h"

namespace lodge::random {

enum class NoiseGenerator : int {
  kPhilox = 0,    // default: Philox4x32-10 + Box-Muller (philox.h), a true Gaussian
  kCtrNorm1 = 1,  // parity with the golden runs (ctrnorm.h)
};

// "default" / "philox" -> kPhilox, "ctrnorm1" -> kCtrNorm1; InvalidArgument naming `flag`.
StatusOr<NoiseGenerator> ParseNoiseGenerator(const std::string& text, const std::string& flag);
const char* NoiseGeneratorName(NoiseGenerator generator);  // "philox" | "ctrnorm1"

// Stream ids (golden README, "Noise", table of call sites).
enum class NoiseStream : uint64_t {
  kInitial = 0,  // x_T: torch.randn(shape) at the start of every sampler
  kStep = 1,     // DDIM z (randn_like(x)) / DDPM p_sample noise (drawn at every i, incl. 0)
  kStyle = 2,    // Refine_DanceDecoder.forward torch.randn(B, 256): uncond pass, then cond pass
  kQSample = 3,  // DDPM inpainting q_sample(value, i - 1) noise
};

// Identifies one window's share of one top-level sampler invocation.
struct NoiseKey {
  uint64_t seed = 0;
  uint64_t invocation =
      0;  // 0 = first top-level sampler call of a run (official: global), 1 = local
  int64_t batch_index = 0;  // b: this window's row in the official batched call
  int64_t batch_size = 1;   // B: rows of that call
  NoiseGenerator generator = NoiseGenerator::kPhilox;
};

// Fills out[0..count) with row `key.batch_index` of call `call` of `stream`: stream values
// [(call*B + b)*count, ... + count).
void FillNoise(const NoiseKey& key, NoiseStream stream, int64_t call, int64_t count, float* out);

// Values offset .. offset+n-1 of (seed, invocation, stream) of `generator` (the raw stream).
void FillStream(NoiseGenerator generator, uint64_t seed, uint64_t invocation, NoiseStream stream,
                uint64_t offset, int64_t n, float* out);

}  // namespace lodge::random

#endif  // LODGE_COMMON_RANDOM_NOISE_H_
