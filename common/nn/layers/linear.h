// Parameter views of the basic layers, read from a bundle (no copies: pointers into the mapped
// file), and their application (ops/gemm.h for the products).
//   Linear     "<name>.weight" (out, in), "<name>.bias" (out): y = x W^T + b  (torch nn.Linear)
//   LayerNorm  "<name>.weight" (dim), "<name>.bias" (dim), eps 1e-5 (spec §2.1)
// x, y are (rows, ·) row-major. Immutable after loading; thread-safe.
#ifndef LODGE_COMMON_NN_LAYERS_LINEAR_H_
#define LODGE_COMMON_NN_LAYERS_LINEAR_H_

#include <Eigen/Core>
#include <string>

#include "common/base/status.h"
#include "common/base/tensor.h"
#include "common/bundle/bundle.h"
#include "common/nn/ops/gemm.h"

namespace lodge::nn {

using MatrixRef = Eigen::Ref<MatrixRM>;
using ConstMatrixRef = Eigen::Ref<const MatrixRM>;

// Rows per pool task of the row-wise ops (LayerNorm, rotary, FiLM): small enough to spread a
// 256-row pass over 16 threads, large enough that a task outweighs its hand-off.
inline constexpr int64_t kRowBlock = 16;

struct Linear {
  const float* weight = nullptr;  // (out, in) row-major
  const float* bias = nullptr;    // (out)
  int out = 0;
  int in = 0;
  // (out, in) bf16 copy of weight, owned by the network (DecoderCore::ConvertWeights); when set,
  // Apply multiplies in bf16 (fp32 accumulation), else in fp32.
  const ops::Bf16* weight_bf16 = nullptr;
  // The bf16 weight packed for the library's inner product (ops::PackedBf16Weight; owned by the
  // network, may be null or empty) and the packed tile of this Linear's output row 0 (a Rows
  // view of a larger packed weight).
  const ops::PackedBf16Weight* weight_packed = nullptr;
  int64_t packed_tile0 = 0;

  static StatusOr<Linear> Load(const bundle::Bundle& bundle, const std::string& name, int out,
                               int in);
  ConstMatrixMap W() const { return ConstMatrixMap(weight, out, in); }
  ConstRowVectorMap b() const { return ConstRowVectorMap(bias, out); }
  // A view of output rows [first, first + count) (e.g. the Q, K or V part of in_proj).
  // The packed blocks carry over when the view's tiles are whole packed tiles (first a multiple
  // of ops::kTileCols, and count too unless the view runs to the last row).
  Linear Rows(int first, int count) const {
    const int64_t off = static_cast<int64_t>(first) * in;
    Linear v{weight + off, bias + first, count, in,
             weight_bf16 != nullptr ? weight_bf16 + off : nullptr};
    if (weight_packed != nullptr && first % ops::kTileCols == 0 &&
        (count % ops::kTileCols == 0 || first + count == out)) {
      v.weight_packed = weight_packed;
      v.packed_tile0 = packed_tile0 + first / ops::kTileCols;
    }
    return v;
  }
  ops::Precision precision() const {
    return weight_bf16 != nullptr ? ops::Precision::kBf16 : ops::Precision::kFp32;
  }
  // y = x W^T + b, then GELU (erf) if `gelu` (one fused library call); y must not alias x.
  // ws: the window's GEMM workspace (ops/gemm.h).
  void Apply(const ConstMatrixRef& x, MatrixRef y, ops::GemmWorkspace& ws, bool gelu = false) const;
  // Apply in bf16 precision (weight_bf16 must be set) on bf16 activations (ops::DenseBf16):
  // input x (fp32, stride ldx) or xb (bf16, (rows, in) dense), output y (fp32, stride ldy) or
  // yb (bf16, (rows, out) dense); exactly one of each.
  void ApplyBf16(const float* x, int64_t ldx, const ops::Bf16* xb, float* y, int64_t ldy,
                 ops::Bf16* yb, int64_t rows, ops::GemmWorkspace& ws, bool gelu = false) const;
  ops::DenseWeight Weight() const;
  // The same as one product of ops::DenseBf16Rows.
  ops::DenseJob Bf16Job(const float* x, int64_t ldx, const ops::Bf16* xb, float* y, int64_t ldy,
                        ops::Bf16* yb, bool gelu = false) const;
};

struct LayerNorm {
  const float* gamma = nullptr;
  const float* beta = nullptr;
  int dim = 0;

  static StatusOr<LayerNorm> Load(const bundle::Bundle& bundle, const std::string& name, int dim);
  // y may equal x.
  void Apply(const ConstMatrixRef& x, MatrixRef y) const;
  // `rows` rows of x (x_stride floats apart) into y (y_stride); y may equal x.
  void ApplyRows(const float* x, int64_t x_stride, int64_t rows, float* y, int64_t y_stride) const;
  // As Apply, the rows split over ws's pool in blocks of kRowBlock (ops/intra_op_pool.h).
  void Apply(const ConstMatrixRef& x, MatrixRef y, ops::GemmWorkspace& ws) const;
};

// Reads one float tensor of exactly `shape`; errors name the tensor.
StatusOr<const float*> LoadTensor(const bundle::Bundle& bundle, const std::string& name,
                                  const std::vector<int64_t>& shape);

}  // namespace lodge::nn

#endif  // LODGE_COMMON_NN_LAYERS_LINEAR_H_
