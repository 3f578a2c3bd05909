// ctrnorm-1: the counter-based, bit-reproducible N(0,1)-like generator the golden runs used in
// place of torch.randn (definition: ../shared/golden/README.md, section "Noise", and
// ../shared/golden/ctrnorm.py). Every value is addressed by (seed, invocation, stream, g), g being
// the index of the value within its (seed, invocation, stream) sequence, so any draw can be
// regenerated without replaying the ones before it.
//
// Values are Irwin-Hall(12) - 6 on a 2^-21 grid (mean 0, variance ~1, range [-6, 6)): not a true
// Gaussian, which is why it is only the parity generator (`--noise ctrnorm1`); the default is
// Philox4x32-10 + Box-Muller (philox.h). Integer arithmetic plus one float64 -> float32 rounding,
// so any IEEE-754 platform reproduces it bit for bit.
//
// Thread safety: pure functions.
#ifndef LODGE_COMMON_RANDOM_CTRNORM_H_
#define LODGE_COMMON_RANDOM_CTRNORM_H_

#include <cstdint>

namespace lodge::random {

// The g-th value of stream (seed, invocation, stream).
float CtrNorm1(uint64_t seed, uint64_t invocation, uint64_t stream, uint64_t g);

// Writes values offset .. offset+n-1 of (seed, invocation, stream) to out[0..n).
void CtrNorm1Fill(uint64_t seed, uint64_t invocation, uint64_t stream, uint64_t offset, int64_t n,
                  float* out);

}  // namespace lodge::random

#endif  // LODGE_COMMON_RANDOM_CTRNORM_H_
