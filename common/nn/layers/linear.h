// Parameter views of the basic layers, read from a bundle (no copies: pointers into the mapped
// file), and their application with Eigen.
//   Linear     "<name>.weight" (out, in), "<name>.bias" (out): y = x W^T + b  (torch nn.Linear)
//   LayerNorm  "<name>.weight" (dim), "<name>.bias" (dim), eps 1e-5 (spec §2.1)
// x, y are (rows, ·) row-major. Immutable after loading; thread-safe.
#ifndef LODGE_COMMON_NN_LAYERS_LINEAR_H_
#define LODGE_COMMON_NN_LAYERS_LINEAR_H_

#include <string>

#include <Eigen/Core>

#include "common/base/status.h"
#include "common/base/tensor.h"
#include "common/bundle/bundle.h"
#include "common/nn/ops/gemm.h"

namespace lodge::nn {

using MatrixRef = Eigen::Ref<MatrixRM>;
using ConstMatrixRef = Eigen::Ref<const MatrixRM>;

struct Linear {
  const float* weight = nullptr;  // (out, in) row-major
  const float* bias = nullptr;    // (out)
  int out = 0;
  int in = 0;

  static StatusOr<Linear> Load(const bundle::Bundle& bundle, const std::string& name, int out,
                               int in);
  ConstMatrixMap W() const { return ConstMatrixMap(weight, out, in); }
  ConstRowVectorMap b() const { return ConstRowVectorMap(bias, out); }
  // A view of output rows [first, first + count) (e.g. the Q, K or V part of in_proj).
  Linear Rows(int first, int count) const {
    return Linear{weight + static_cast<int64_t>(first) * in, bias + first, count, in};
  }
  // y = x W^T + b (bias first, then the product accumulated, as torch addmm); y must not alias
  // x. ws: packing workspace of the GEMM (ops/gemm.h).
  void Apply(const ConstMatrixRef& x, MatrixRef y, ops::GemmWorkspace& ws) const;
};

struct LayerNorm {
  const float* gamma = nullptr;
  const float* beta = nullptr;
  int dim = 0;

  static StatusOr<LayerNorm> Load(const bundle::Bundle& bundle, const std::string& name, int dim);
  // y may equal x.
  void Apply(const ConstMatrixRef& x, MatrixRef y) const;
};

// Reads one float tensor of exactly `shape`; errors name the tensor.
StatusOr<const float*> LoadTensor(const bundle::Bundle& bundle, const std::string& name,
                                  const std::vector<int64_t>& shape);

}  // namespace lodge::nn

#endif  // LODGE_COMMON_NN_LAYERS_LINEAR_H_
