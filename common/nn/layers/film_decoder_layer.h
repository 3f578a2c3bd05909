// FilmDecoderLayer: one layer of `seqTransDecoder.stack.{i}` (the official
// FiLMTransformerDecoderLayer; spec §2.1), pre-norm, dropout inactive, no masks:
//   (s_k, b_k) = split(film_k.block.1(Mish(f)))                 k = 1, 2, 3; scale first
//   (computed by the caller for all layers at once, DecoderCore; passed as `film`)
//   x = x + ((1+s1) SA(LN1 x) + b1)
//   x = x + ((1+s2) CA(LN2 x, mem) + b2)
//   x = x + ((1+s3) FF(LN3 x) + b3)
// with SA(y) = MHA(q = k = rot(y), v = y), CA(y, mem) = MHA(q = rot(y), k = rot(mem), v = mem).
//
// Checkpoint tensors (relative to the layer): self_attn.*, multihead_attn.* (attention_layer.h),
// linear1.{weight (FF, D), bias}, linear2.{weight (D, FF), bias}, norm{1,2,3}.{weight, bias} (D),
// film{1,2,3}.block.1.{weight (2D, D), bias (2D)}.
//
// The cross-attention memory comes in two parts (see ops/attention.h): the music rows' K/V,
// cached per window (MusicContext, MusicKeysValues), and the few tail rows (time tokens, style
// token) whose K/V are computed per pass here. Weights are immutable views; buffers are
// caller-owned. The row-wise work (FiLM residual, the next LayerNorm and rotary, fused per row)
// is split over the workspace's pool in fixed row blocks (kRowBlock).
#ifndef LODGE_COMMON_NN_LAYERS_FILM_DECODER_LAYER_H_
#define LODGE_COMMON_NN_LAYERS_FILM_DECODER_LAYER_H_

#include <string>

#include "common/base/status.h"
#include "common/base/tensor.h"
#include "common/bundle/bundle.h"
#include "common/nn/layers/attention_layer.h"
#include "common/nn/layers/linear.h"
#include "common/nn/layers/rotary.h"

namespace lodge::nn {

// Per-pass memory of a decoder layer's cross-attention.
struct CrossMemory {
  const MatrixRM* music_keys;    // (Lc, D) cached K of the music rows
  const MatrixRM* music_values;  // (Lc, D) cached V
  const MatrixRM* tail;          // (n_tail, D) normalized tail rows (values)
  const MatrixRM* tail_rotated;  // (n_tail, D) rotated tail rows, positions Lc..Lc+n_tail-1
  // bf16 precision: K and V of the whole memory in bf16, (Lc + n_tail, D) each, the music rows
  // filled (music_keys / music_values rounded, cached per window by the scratch); the layer
  // writes the tail rows.
  ops::Bf16* keys_bf16 = nullptr;
  ops::Bf16* values_bf16 = nullptr;
};

struct FilmDecoderLayer {
  AttentionWeights self_attn, cross_attn;
  Linear linear1, linear2;
  LayerNorm norm1, norm2, norm3;
  Linear film[3];  // (2D, D)
  int num_heads = 0;
  static StatusOr<FilmDecoderLayer> Load(const bundle::Bundle& bundle, const std::string& name,
                                         int dim, int ff_size, int num_heads);
  // Step-invariant cross-attention K/V of the music memory rows (positions 0..Lc-1).
  void MusicKeysValues(const MatrixRM& memory_music, const RotaryTable& rotary, MatrixRM& keys,
                       MatrixRM& values, ops::GemmWorkspace& ws) const;
  // FiLM vectors of this layer for film_in = Mish(t_vec + c_hid): (1, 2D) rows of
  // film_k.block.1(film_in) = [scale_k | shift_k] for k = 0, 1, 2, contiguous (6D floats).
  void FilmVectors(const ConstMatrixRef& film_in, MatrixRef out, ops::GemmWorkspace& ws) const;
  // h (rows, D) updated in place; film_vectors: the 6D floats of FilmVectors. `observe`, if
  // set, is called with ("self_attn.query_rotated" | "self_attn.out", view).
  template <typename ObserveFn>
  void Forward(MatrixRef h, const float* film_vectors, const CrossMemory& mem,
               const RotaryTable& rotary, LayerBuffers& buf, ObserveFn&& observe) const;
  void Forward(MatrixRef h, const float* film_vectors, const CrossMemory& mem,
               const RotaryTable& rotary, LayerBuffers& buf) const;

  // Forward's two halves. SelfAttentionPart: buf.sub = SA(LN1 h), h unchanged (a function of h
  // alone: DecoderCore reuses it between the two passes of a step). CrossAndFeedForward: the
  // rest of the layer, from h and buf.sub.
  void SelfAttentionPart(MatrixRef h, const RotaryTable& rotary, LayerBuffers& buf) const;
  void CrossAndFeedForward(MatrixRef h, const float* film_vectors, const CrossMemory& mem,
                           const RotaryTable& rotary, LayerBuffers& buf) const;

 private:
  // CrossAndFeedForward in bf16 precision: bf16 activations between the GEMMs, each FiLM
  // residual and LayerNorm run in the tasks of the projection that reads them.
  void CrossAndFeedForwardBf16(MatrixRef h, const float* film_vectors, const CrossMemory& mem,
                               const RotaryTable& rotary, LayerBuffers& buf) const;
};

template <typename ObserveFn>
void FilmDecoderLayer::Forward(MatrixRef h, const float* film_vectors, const CrossMemory& mem,
                               const RotaryTable& rotary, LayerBuffers& buf,
                               ObserveFn&& observe) const {
  SelfAttentionPart(h, rotary, buf);
  observe("self_attn.query_rotated", buf.rot);
  observe("self_attn.out", buf.sub);
  CrossAndFeedForward(h, film_vectors, mem, rotary, buf);
}

}  // namespace lodge::nn

#endif  // LODGE_COMMON_NN_LAYERS_FILM_DECODER_LAYER_H_
