#include "common/pipeline/normalizer.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace lodge::pipeline {

StatusOr<Normalizer> Normalizer::Create(std::vector<float> scale, std::vector<float> min,
                                        const char* what) {
  if (scale.empty() || scale.size() != min.size())
    return InvalidArgumentError(std::string(what) +
                                ": scale_ and min_ must have the same non-zero length");
  for (size_t i = 0; i < scale.size(); ++i)
    if (!std::isfinite(scale[i]) || scale[i] == 0.0f || !std::isfinite(min[i]))
      return InvalidArgumentError(std::string(what) + ": scale_/min_ dim " + std::to_string(i) +
                                  " is zero or not finite");
  Normalizer n;
  n.scale_ = std::move(scale);
  n.min_ = std::move(min);
  return n;
}

StatusOr<Normalizer> Normalizer::FromBundle(const bundle::Bundle& bundle, int dims) {
  LODGE_ASSIGN_OR_RETURN(const bundle::ConstTensor s,
                         bundle.Tensor("normalizer.scale_", {int64_t{dims}}));
  LODGE_ASSIGN_OR_RETURN(const bundle::ConstTensor m,
                         bundle.Tensor("normalizer.min_", {int64_t{dims}}));
  return Create(std::vector<float>(s.data, s.data + dims),
                std::vector<float>(m.data, m.data + dims),
                (bundle.path() + ": normalizer").c_str());
}

void Normalizer::Normalize(float* rows, int64_t n) const {
  const int d = dims();
  for (int64_t r = 0; r < n; ++r) {
    float* x = rows + r * d;
    for (int j = 0; j < d; ++j) {
      float v = x[j] * scale_[j];
      v += min_[j];
      x[j] = std::clamp(v, -1.0f, 1.0f);
    }
  }
}

void Normalizer::Unnormalize(float* rows, int64_t n) const {
  const int d = dims();
  for (int64_t r = 0; r < n; ++r) {
    float* x = rows + r * d;
    for (int j = 0; j < d; ++j) {
      float v = std::clamp(x[j], -1.0f, 1.0f);
      v -= min_[j];
      x[j] = v / scale_[j];
    }
  }
}

}  // namespace lodge::pipeline
