// EncoderLayer: one layer of the music encoder `cond_encoder.{i}` (the official custom
// TransformerEncoderLayer with rotary; spec §2.1), pre-norm, no FiLM:
//   x = x + SA(LN1 x);  x = x + W2 GELU(W1 LN2 x)
// Checkpoint tensors (relative to the layer): self_attn.* (attention_layer.h),
// linear1.{weight (FF, D), bias}, linear2.{weight (D, FF), bias}, norm{1,2}.{weight, bias} (D).
// Immutable after Load; buffers are caller-owned.
#ifndef LODGE_COMMON_NN_LAYERS_ENCODER_LAYER_H_
#define LODGE_COMMON_NN_LAYERS_ENCODER_LAYER_H_

#include <string>

#include "common/base/status.h"
#include "common/base/tensor.h"
#include "common/bundle/bundle.h"
#include "common/nn/layers/attention_layer.h"
#include "common/nn/layers/linear.h"
#include "common/nn/layers/rotary.h"

namespace lodge::nn {

struct EncoderLayer {
  AttentionWeights self_attn;
  Linear linear1, linear2;
  LayerNorm norm1, norm2;
  int num_heads = 0;
  static StatusOr<EncoderLayer> Load(const bundle::Bundle& bundle, const std::string& name, int dim,
                                     int ff_size, int num_heads);
  // x (rows, D) updated in place.
  void Forward(MatrixRef x, const RotaryTable& rotary, LayerBuffers& buf) const;
};

}  // namespace lodge::nn

#endif  // LODGE_COMMON_NN_LAYERS_ENCODER_LAYER_H_
