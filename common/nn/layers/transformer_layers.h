// The two transformer layers of LODGE (spec §2.1), pre-norm, dropout inactive, no masks:
//
// EncoderLayer (music encoder `cond_encoder.{i}`; custom TransformerEncoderLayer with rotary):
//   x = x + SA(LN1 x);  x = x + W2 GELU(W1 LN2 x)
// FilmDecoderLayer (`seqTransDecoder.stack.{i}`, FiLMTransformerDecoderLayer):
//   (s_k, b_k) = split(film_k.block.1(Mish(f)))                 k = 1, 2, 3; scale first
//   x = x + ((1+s1) SA(LN1 x) + b1)
//   x = x + ((1+s2) CA(LN2 x, mem) + b2)
//   x = x + ((1+s3) FF(LN3 x) + b3)
// with SA(y) = MHA(q = k = rot(y), v = y), CA(y, mem) = MHA(q = rot(y), k = rot(mem), v = mem).
//
// Checkpoint tensors (relative to the layer): self_attn.in_proj_weight (3D, D) rows [Wq; Wk; Wv],
// self_attn.in_proj_bias (3D), self_attn.out_proj.{weight (D, D), bias}, multihead_attn.* (the
// same, decoder only), linear1.{weight (FF, D), bias}, linear2.{weight (D, FF), bias},
// norm{1,2(,3)}.{weight, bias} (D), film{1,2,3}.block.1.{weight (2D, D), bias (2D)} (decoder).
//
// The decoder's cross-attention memory comes in two parts (see ops/attention.h): the music rows'
// K/V, cached per window (MusicContext), and the few tail rows (time tokens, style token) whose
// K/V are computed per pass here. Weights are immutable views; buffers are caller-owned.
#ifndef LODGE_COMMON_NN_LAYERS_TRANSFORMER_LAYERS_H_
#define LODGE_COMMON_NN_LAYERS_TRANSFORMER_LAYERS_H_

#include <string>

#include "common/base/status.h"
#include "common/base/tensor.h"
#include "common/bundle/bundle.h"
#include "common/nn/layers/linear.h"
#include "common/nn/layers/rotary.h"

namespace lodge::nn {

struct AttentionWeights {
  Linear in_proj;   // (3D, D)
  Linear out_proj;  // (D, D)
  static StatusOr<AttentionWeights> Load(const bundle::Bundle& bundle, const std::string& name,
                                         int dim);
  Linear qk() const { return in_proj.Rows(0, 2 * out_proj.out); }
  Linear q() const { return in_proj.Rows(0, out_proj.out); }
  Linear k() const { return in_proj.Rows(out_proj.out, out_proj.out); }
  Linear v() const { return in_proj.Rows(2 * out_proj.out, out_proj.out); }
};

// Work buffers for one layer application on `rows` tokens (sized once, reused for every layer).
struct LayerBuffers {
  MatrixRM xn;            // (rows, D) LayerNorm output
  MatrixRM rot;           // (rows, D) rotated
  MatrixRM qk;            // (rows, 2D) self-attention Q|K
  MatrixRM q;             // (rows, D) cross-attention Q
  MatrixRM v;             // (rows, D)
  MatrixRM attn;          // (rows, D) attention heads before out_proj
  MatrixRM sub;           // (rows, D) sublayer output
  MatrixRM ff;            // (rows, FF)
  MatrixRM self_scores;   // (rows, rows)
  MatrixRM cross_scores;  // (rows, memory rows)
  MatrixRM tail_k, tail_v;  // (memory tail rows, D)
  RowVectorF film;        // (2D)
  ops::GemmWorkspace gemm;  // packing buffers of every GEMM (grows in the first pass)
  void Resize(int rows, int dim, int ff_size, int memory_rows, int tail_rows);
};

// One self-attention sublayer body: out = out_proj(MHA(rot(xn), rot(xn), xn)); rot(xn) is left
// in buf.rot (the golden "self_attn.query_rotated"), the result in buf.sub.
void SelfAttention(const AttentionWeights& w, const RotaryTable& rotary, int num_heads,
                   const ConstMatrixRef& xn, LayerBuffers& buf);

struct EncoderLayer {
  AttentionWeights self_attn;
  Linear linear1, linear2;
  LayerNorm norm1, norm2;
  int num_heads = 0;
  static StatusOr<EncoderLayer> Load(const bundle::Bundle& bundle, const std::string& name,
                                     int dim, int ff_size, int num_heads);
  // x (rows, D) updated in place.
  void Forward(MatrixRef x, const RotaryTable& rotary, LayerBuffers& buf) const;
};

// Per-pass memory of a decoder layer's cross-attention.
struct CrossMemory {
  const MatrixRM* music_keys;    // (Lc, D) cached K of the music rows
  const MatrixRM* music_values;  // (Lc, D) cached V
  const MatrixRM* tail;          // (n_tail, D) normalized tail rows (values)
  const MatrixRM* tail_rotated;  // (n_tail, D) rotated tail rows, positions Lc..Lc+n_tail-1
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
  // h (rows, D) updated in place; film_in = Mish(t_vec + c_hid) (D). `observe`, if set, is
  // called with ("self_attn.query_rotated" | "self_attn.out", view).
  template <typename ObserveFn>
  void Forward(MatrixRef h, const ConstRowVectorMap& film_in, const CrossMemory& mem,
               const RotaryTable& rotary, LayerBuffers& buf, ObserveFn&& observe) const;
  void Forward(MatrixRef h, const ConstRowVectorMap& film_in, const CrossMemory& mem,
               const RotaryTable& rotary, LayerBuffers& buf) const;

 private:
  void SelfAttentionPart(MatrixRef h, const RotaryTable& rotary, LayerBuffers& buf) const;
  void FilmResidual(int k, const ConstRowVectorMap& film_in, MatrixRef h, LayerBuffers& buf) const;
  void CrossAndFeedForward(MatrixRef h, const ConstRowVectorMap& film_in, const CrossMemory& mem,
                           const RotaryTable& rotary, LayerBuffers& buf) const;
};

template <typename ObserveFn>
void FilmDecoderLayer::Forward(MatrixRef h, const ConstRowVectorMap& film_in,
                               const CrossMemory& mem, const RotaryTable& rotary,
                               LayerBuffers& buf, ObserveFn&& observe) const {
  SelfAttentionPart(h, rotary, buf);
  observe("self_attn.query_rotated", buf.rot);
  observe("self_attn.out", buf.sub);
  FilmResidual(0, film_in, h, buf);
  CrossAndFeedForward(h, film_in, mem, rotary, buf);
}

}  // namespace lodge::nn

#endif  // LODGE_COMMON_NN_LAYERS_TRANSFORMER_LAYERS_H_
