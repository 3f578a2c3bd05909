#include "common/nn/layers/linear.h"

#include "common/base/check.h"
#include "common/nn/ops/intra_op_pool.h"
#include "common/nn/ops/layer_norm.h"

namespace lodge::nn {

StatusOr<const float*> LoadTensor(const bundle::Bundle& bundle, const std::string& name,
                                  const std::vector<int64_t>& shape) {
  LODGE_ASSIGN_OR_RETURN(bundle::ConstTensor t, bundle.Tensor(name, shape));
  if (t.data == nullptr) return InternalError("bundle tensor " + name + " has no data");
  return t.data;
}

StatusOr<Linear> Linear::Load(const bundle::Bundle& bundle, const std::string& name, int out,
                              int in) {
  Linear l;
  l.out = out;
  l.in = in;
  LODGE_ASSIGN_OR_RETURN(l.weight, LoadTensor(bundle, name + ".weight", {out, in}));
  LODGE_ASSIGN_OR_RETURN(l.bias, LoadTensor(bundle, name + ".bias", {out}));
  return l;
}

void Linear::Apply(const ConstMatrixRef& x, MatrixRef y, ops::GemmWorkspace& ws, bool gelu) const {
  LODGE_CHECK(x.cols() == in && y.cols() == out && y.rows() == x.rows(),
              "Linear(%d->%d) applied to (%ld, %ld) -> (%ld, %ld)", in, out,
              static_cast<long>(x.rows()), static_cast<long>(x.cols()), static_cast<long>(y.rows()),
              static_cast<long>(y.cols()));
  ops::Dense(x.data(), x.outerStride(), Weight(), bias, gelu, precision(), y.data(),
             y.outerStride(), x.rows(), ws);
}

ops::DenseWeight Linear::Weight() const {
  return ops::DenseWeight{
      weight,
      weight_bf16,
      out,
      in,
      weight_packed != nullptr && !weight_packed->empty() ? weight_packed : nullptr,
      packed_tile0};
}

ops::DenseJob Linear::Bf16Job(const float* x, int64_t ldx, const ops::Bf16* xb, float* y,
                              int64_t ldy, ops::Bf16* yb, bool gelu) const {
  LODGE_CHECK(weight_bf16 != nullptr, "Linear(%d->%d): bf16 activations without bf16 weights", in,
              out);
  return ops::DenseJob{x, ldx, xb, Weight(), bias, gelu, y, ldy, yb};
}

void Linear::ApplyBf16(const float* x, int64_t ldx, const ops::Bf16* xb, float* y, int64_t ldy,
                       ops::Bf16* yb, int64_t rows, ops::GemmWorkspace& ws, bool gelu) const {
  LODGE_CHECK(weight_bf16 != nullptr, "Linear(%d->%d): bf16 activations without bf16 weights", in,
              out);
  ops::DenseBf16(x, ldx, xb, Weight(), bias, gelu, y, ldy, yb, rows, ws);
}

StatusOr<LayerNorm> LayerNorm::Load(const bundle::Bundle& bundle, const std::string& name,
                                    int dim) {
  LayerNorm n;
  n.dim = dim;
  LODGE_ASSIGN_OR_RETURN(n.gamma, LoadTensor(bundle, name + ".weight", {dim}));
  LODGE_ASSIGN_OR_RETURN(n.beta, LoadTensor(bundle, name + ".bias", {dim}));
  return n;
}

void LayerNorm::Apply(const ConstMatrixRef& x, MatrixRef y) const {
  LODGE_CHECK(x.cols() == dim && y.cols() == dim && y.rows() == x.rows(), "LayerNorm shapes");
  ops::LayerNormRows(x.data(), x.outerStride(), x.rows(), dim, gamma, beta, y.data(),
                     y.outerStride());
}

void LayerNorm::ApplyRows(const float* x, int64_t x_stride, int64_t rows, float* y,
                          int64_t y_stride) const {
  ops::LayerNormRows(x, x_stride, rows, dim, gamma, beta, y, y_stride);
}

void LayerNorm::Apply(const ConstMatrixRef& x, MatrixRef y, ops::GemmWorkspace& ws) const {
  LODGE_CHECK(x.cols() == dim && y.cols() == dim && y.rows() == x.rows(), "LayerNorm shapes");
  const float* xd = x.data();
  float* yd = y.data();
  const int64_t xs = x.outerStride(), ys = y.outerStride();
  ws.pool().ForRowBlocks(x.rows(), kRowBlock, [&](int64_t r0, int64_t r1, int) {
    ApplyRows(xd + r0 * xs, xs, r1 - r0, yd + r0 * ys, ys);
  });
}

}  // namespace lodge::nn
