#include "common/nn/layers/encoder_layer.h"

#include "common/nn/ops/activations.h"

namespace lodge::nn {

StatusOr<EncoderLayer> EncoderLayer::Load(const bundle::Bundle& bundle, const std::string& name,
                                          int dim, int ff_size, int num_heads) {
  EncoderLayer l;
  l.num_heads = num_heads;
  LODGE_ASSIGN_OR_RETURN(l.self_attn, AttentionWeights::Load(bundle, name + ".self_attn", dim));
  LODGE_ASSIGN_OR_RETURN(l.linear1, Linear::Load(bundle, name + ".linear1", ff_size, dim));
  LODGE_ASSIGN_OR_RETURN(l.linear2, Linear::Load(bundle, name + ".linear2", dim, ff_size));
  LODGE_ASSIGN_OR_RETURN(l.norm1, LayerNorm::Load(bundle, name + ".norm1", dim));
  LODGE_ASSIGN_OR_RETURN(l.norm2, LayerNorm::Load(bundle, name + ".norm2", dim));
  return l;
}

void EncoderLayer::Forward(MatrixRef x, const RotaryTable& rotary, LayerBuffers& buf) const {
  SelfAttention(self_attn, norm1, rotary, num_heads, x, buf);
  x += buf.sub;
  norm2.Apply(x, buf.xn, buf.gemm);
  linear1.Apply(buf.xn, buf.ff, buf.gemm, /*gelu=*/true);  // GELU fused into the GEMM
  linear2.Apply(buf.ff, buf.sub, buf.gemm);
  x += buf.sub;
}

}  // namespace lodge::nn
