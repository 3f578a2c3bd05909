// The motion normalizer of the official code (dld/data/utils/preprocess.py MinMaxScaler with
// feature_range (-1, 1), clip = True; spec §3.3), from the bundle's `normalizer.scale_` and
// `normalizer.min_` (139,) float32.
//
//   Normalize(x)   = clip(x * scale_ + min_, -1, 1)      (transform, in place)
//   Unnormalize(y) = (clip(y, -1, 1) - min_) / scale_     (unnormalize: clip, inverse_transform)
// float32, in this order of operations. Rows are (n, 139) row-major.
//
// Thread safety: immutable after construction.
#ifndef LODGE_COMMON_PIPELINE_NORMALIZER_H_
#define LODGE_COMMON_PIPELINE_NORMALIZER_H_

#include <cstdint>
#include <vector>

#include "common/base/status.h"
#include "common/bundle/bundle.h"

namespace lodge::pipeline {

class Normalizer {
 public:
  // InvalidArgument unless both have `dims` entries, all finite, scale_ non-zero.
  static StatusOr<Normalizer> Create(std::vector<float> scale, std::vector<float> min,
                                     const char* what);
  static StatusOr<Normalizer> FromBundle(const bundle::Bundle& bundle, int dims);

  int dims() const { return static_cast<int>(scale_.size()); }
  void Normalize(float* rows, int64_t n) const;
  void Unnormalize(float* rows, int64_t n) const;

 private:
  std::vector<float> scale_, min_;
};

}  // namespace lodge::pipeline

#endif  // LODGE_COMMON_PIPELINE_NORMALIZER_H_
