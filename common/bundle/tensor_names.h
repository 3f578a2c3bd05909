// The tensor-name table: every tensor a bundle must hold, with its shape, derived from a
// BundleConfig (spec §2.4; checked against ../shared/golden/keys_global.json and
// keys_local.json, which list the 249 / 350 tensors of the released networks in state_dict
// order).
//
// Network keys are relative to the network (`DanceDecoder.` stripped); in the bundle they are
// prefixed `global.` / `local.`. Schedule buffers are `<net>.diffusion.<buffer>` (the 13
// `diffusion.<buffer>` (1000,) tensors of each checkpoint), the normalizer `normalizer.<field>`
// (139,), and the optional skeleton `skeleton.rest_joints` (55, 3).
//
// Fixed multipliers of the architecture (EDGE/LODGE model.py, spec §2.1-2.4): time MLP width
// 4*D, time tokens 2*D (two tokens), FiLM blocks 2*D (scale, shift), attention in_proj 3*D,
// rotary buffer D/2 values; the MappingNet has a 2-layer shared trunk and one 2-layer head per
// genre.
//
// Thread-safety: pure functions.
#ifndef LODGE_COMMON_BUNDLE_TENSOR_NAMES_H_
#define LODGE_COMMON_BUNDLE_TENSOR_NAMES_H_

#include <cstdint>
#include <string>
#include <vector>

#include "common/bundle/bundle.h"

namespace lodge::bundle {

enum class NetworkKind { kGlobal, kLocal };

// How `lodge convert --random` fills a tensor (ignored by the converter and the loader).
enum class InitKind {
  kNormal,       // small seeded Gaussian (weights, biases, embeddings)
  kOnes,         // LayerNorm gain
  kZeros,        // LayerNorm bias
  kRotaryFreqs,  // the real rotary buffer 10000^(-2i/D) (spec §2.1 "Rotary")
  kData,         // schedule / normalizer / skeleton: filled by their own code
};

struct TensorSpec {
  std::string name;
  std::vector<int64_t> shape;
  InitKind init = InitKind::kNormal;
};

// "global" / "local".
const char* NetworkPrefix(NetworkKind kind);

// The network's tensors relative to the network, in state_dict order.
std::vector<TensorSpec> NetworkTensorSpecs(const NetworkConfig& config, NetworkKind kind);

// The 13 diffusion buffer names (spec §2.4), in state_dict order; each has shape (1000,).
const std::vector<std::string>& ScheduleBufferNames();
inline constexpr int64_t kScheduleSteps = 1000;  // n_timestep (spec §2.5)

// Normalizer fields stored in the bundle, in this order: scale_, min_, data_min_, data_max_,
// data_range_ (MinMaxScaler attributes; spec §3.3, §5).
const std::vector<std::string>& NormalizerFieldNames();

inline constexpr char kSkeletonTensorName[] = "skeleton.rest_joints";
inline constexpr int64_t kSkeletonJoints = 55;  // smplx_neu_J_1.npy (55, 3) (spec App. B)

// Every tensor a bundle with this config must hold (networks, schedules, normalizer), with
// full bundle names. The skeleton is optional and not included.
std::vector<TensorSpec> RequiredBundleTensors(const BundleConfig& config);
// The tensors a bundle may hold in addition (skeleton.rest_joints).
std::vector<TensorSpec> OptionalBundleTensors();

// "(1, 1024, 512)".
std::string ShapeToString(const std::vector<int64_t>& shape);

}  // namespace lodge::bundle

#endif  // LODGE_COMMON_BUNDLE_TENSOR_NAMES_H_
