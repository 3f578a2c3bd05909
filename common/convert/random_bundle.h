// Random (untrained) bundles for development and tests: `lodge convert --random --preset
// tiny|full`. The file has exactly the tensors and shapes of a converted bundle with that
// config and is marked `untrained=true` (every loader warns).
//
// Values: weights, biases and embeddings ~ N(0, 0.02^2) (the output layers final_layer and
// refine_final_layer1 ~ N(0, 0.002^2)) from a seeded SplitMix64 + Box-Muller stream keyed by
// (seed, tensor name), so each tensor is independent of the table order;
// LayerNorm gain 1 / bias 0; rotary buffers the real 10000^(-2i/D) values; the real cosine
// schedule (schedule_buffers.h); an identity-like normalizer (scale_ 1, min_ 0, data range
// [-1, 1]); no skeleton (motion supplies its default). The small scales are meant to keep the
// guided x0 well inside the [-1, 1] clamp (an estimate from the architecture; this library runs
// no forward pass, common/nn does).
//
// Thread-safety: pure functions.
#ifndef LODGE_COMMON_CONVERT_RANDOM_BUNDLE_H_
#define LODGE_COMMON_CONVERT_RANDOM_BUNDLE_H_

#include <cstdint>
#include <string>

#include "common/base/status.h"
#include "common/convert/bundle_writer.h"

namespace lodge::bundle {

inline constexpr float kRandomWeightStd = 0.02f;

BundleContents MakeRandomBundle(const BundleConfig& config, uint64_t seed);
Status WriteRandomBundle(const std::string& path, const BundleConfig& config, uint64_t seed);

}  // namespace lodge::bundle

#endif  // LODGE_COMMON_CONVERT_RANDOM_BUNDLE_H_
