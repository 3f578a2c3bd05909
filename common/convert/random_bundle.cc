#include "common/convert/random_bundle.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>

#include "common/bundle/schedule_buffers.h"
#include "common/bundle/tensor_names.h"

namespace lodge::bundle {
namespace {

constexpr double kRotaryTheta = 10000.0;  // rotary base (spec §2.1 "Rotary")

// The output layers get a tenth of the weight scale (the golden tiny models scale final_layer
// by 0.15 and refine_final_layer1 by 0.3 for the same reason): with D = 512 the residual stream
// reaches O(1), and 0.02 * sqrt(512) * O(1) would put x0 near the [-1, 1] clamp.
constexpr float kOutputLayerScale = 0.1f;

bool IsOutputLayer(const std::string& name) {
  for (const char* layer : {".final_layer.", ".refine_final_layer1."}) {
    if (name.find(layer) != std::string::npos) return true;
  }
  return false;
}

uint64_t SplitMix64(uint64_t* state) {
  uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

uint64_t HashName(const std::string& name, uint64_t seed) {  // FNV-1a, then mixed with seed
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : name) h = (h ^ c) * 1099511628211ull;
  uint64_t s = h ^ (seed * 0x9E3779B97F4A7C15ull);
  return SplitMix64(&s);
}

// Uniform in (0, 1]: 53 random bits.
double Uniform(uint64_t* state) {
  return (static_cast<double>(SplitMix64(state) >> 11) + 1.0) * (1.0 / 9007199254740992.0);
}

void FillNormal(std::vector<float>* v, uint64_t key, float stddev) {
  uint64_t state = key;
  for (size_t i = 0; i < v->size(); i += 2) {
    const double r = std::sqrt(-2.0 * std::log(Uniform(&state)));
    const double a = 2.0 * std::numbers::pi * Uniform(&state);
    (*v)[i] = static_cast<float>(stddev * r * std::cos(a));
    if (i + 1 < v->size()) (*v)[i + 1] = static_cast<float>(stddev * r * std::sin(a));
  }
}

}  // namespace

BundleContents MakeRandomBundle(const BundleConfig& config, uint64_t seed) {
  BundleContents out;
  out.config = config;
  out.untrained = true;
  out.provenance_json =
      nlohmann::json{
          {"random", true}, {"seed", seed}, {"weight_std", static_cast<double>(kRandomWeightStd)}}
          .dump();
  const auto schedule = CosineScheduleBuffers();
  for (const TensorSpec& s : RequiredBundleTensors(config)) {
    int64_t numel = 1;
    for (int64_t d : s.shape) numel *= d;
    std::vector<float> v(static_cast<size_t>(numel), 0.0f);
    switch (s.init) {
      case InitKind::kNormal:
        FillNormal(&v, HashName(s.name, seed),
                   kRandomWeightStd * (IsOutputLayer(s.name) ? kOutputLayerScale : 1.0f));
        break;
      case InitKind::kOnes:
        std::fill(v.begin(), v.end(), 1.0f);
        break;
      case InitKind::kZeros:
        break;
      case InitKind::kRotaryFreqs: {
        // freqs = 1 / theta ** (arange(0, D, 2) / D), D = 2 * numel (float32 like torch).
        const float dim = static_cast<float>(2 * numel);
        for (int64_t i = 0; i < numel; ++i) {
          const float e = static_cast<float>(2 * i) / dim;
          v[i] = 1.0f / std::pow(static_cast<float>(kRotaryTheta), e);
        }
        break;
      }
      case InitKind::kData: {
        const size_t dot = s.name.rfind('.');
        const std::string field = s.name.substr(dot + 1);
        if (s.name.find(".diffusion.") != std::string::npos) {
          v = schedule.at(field);
        } else if (field == "scale_") {
          std::fill(v.begin(), v.end(), 1.0f);
        } else if (field == "min_") {
          // 0: x * 1 + 0.
        } else if (field == "data_min_") {
          std::fill(v.begin(), v.end(), -1.0f);
        } else if (field == "data_max_") {
          std::fill(v.begin(), v.end(), 1.0f);
        } else if (field == "data_range_") {
          std::fill(v.begin(), v.end(), 2.0f);
        }
        break;
      }
    }
    out.tensors[s.name] = std::move(v);
  }
  return out;
}

Status WriteRandomBundle(const std::string& path, const BundleConfig& config, uint64_t seed) {
  return WriteBundle(path, MakeRandomBundle(config, seed));
}

}  // namespace lodge::bundle
