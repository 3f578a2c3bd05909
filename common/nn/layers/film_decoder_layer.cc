#include "common/nn/layers/film_decoder_layer.h"

#include "common/base/check.h"
#include "common/nn/ops/activations.h"
#include "common/nn/ops/attention.h"

namespace lodge::nn {

StatusOr<FilmDecoderLayer> FilmDecoderLayer::Load(const bundle::Bundle& bundle,
                                                  const std::string& name, int dim, int ff_size,
                                                  int num_heads) {
  FilmDecoderLayer l;
  l.num_heads = num_heads;
  LODGE_ASSIGN_OR_RETURN(l.self_attn, AttentionWeights::Load(bundle, name + ".self_attn", dim));
  LODGE_ASSIGN_OR_RETURN(l.cross_attn,
                         AttentionWeights::Load(bundle, name + ".multihead_attn", dim));
  LODGE_ASSIGN_OR_RETURN(l.linear1, Linear::Load(bundle, name + ".linear1", ff_size, dim));
  LODGE_ASSIGN_OR_RETURN(l.linear2, Linear::Load(bundle, name + ".linear2", dim, ff_size));
  LODGE_ASSIGN_OR_RETURN(l.norm1, LayerNorm::Load(bundle, name + ".norm1", dim));
  LODGE_ASSIGN_OR_RETURN(l.norm2, LayerNorm::Load(bundle, name + ".norm2", dim));
  LODGE_ASSIGN_OR_RETURN(l.norm3, LayerNorm::Load(bundle, name + ".norm3", dim));
  for (int k = 0; k < 3; ++k) {
    LODGE_ASSIGN_OR_RETURN(
        l.film[k],
        Linear::Load(bundle, name + ".film" + std::to_string(k + 1) + ".block.1", 2 * dim, dim));
  }
  return l;
}

void FilmDecoderLayer::MusicKeysValues(const MatrixRM& memory_music, const RotaryTable& rotary,
                                       MatrixRM& keys, MatrixRM& values,
                                       ops::GemmWorkspace& ws) const {
  const int rows = static_cast<int>(memory_music.rows());
  const int d = static_cast<int>(memory_music.cols());
  MatrixRM rotated(rows, d);
  rotary.Apply(memory_music.data(), d, rows, 0, rotated.data(), d);
  keys.resize(rows, d);
  values.resize(rows, d);
  cross_attn.k().Apply(rotated, keys, ws);
  cross_attn.v().Apply(memory_music, values, ws);
}

void FilmDecoderLayer::SelfAttentionPart(MatrixRef h, const RotaryTable& rotary,
                                         LayerBuffers& buf) const {
  norm1.Apply(h, buf.xn);
  SelfAttention(self_attn, rotary, num_heads, buf.xn, buf);
}

// h += (1 + scale_k) * buf.sub + shift_k, (scale_k, shift_k) = film_k(film_in).
void FilmDecoderLayer::FilmResidual(int k, const ConstRowVectorMap& film_in, MatrixRef h,
                                    LayerBuffers& buf) const {
  const Linear& f = film[k];
  const int d = f.in;
  buf.film.noalias() = film_in * f.W().transpose();
  buf.film += f.b();
  const float* scale = buf.film.data();
  const float* shift = buf.film.data() + d;
  for (Eigen::Index r = 0; r < h.rows(); ++r) {
    float* hr = h.row(r).data();
    const float* yr = buf.sub.row(r).data();
    for (int i = 0; i < d; ++i) hr[i] += (scale[i] + 1.0f) * yr[i] + shift[i];
  }
}

void FilmDecoderLayer::CrossAndFeedForward(MatrixRef h, const ConstRowVectorMap& film_in,
                                           const CrossMemory& mem, const RotaryTable& rotary,
                                           LayerBuffers& buf) const {
  const int rows = static_cast<int>(h.rows());
  // Cross-attention: q = rot(LN2 h), memory K/V = [cached music rows; tail rows].
  norm2.Apply(h, buf.xn);
  rotary.Apply(buf.xn.data(), buf.xn.outerStride(), rows, 0, buf.rot.data(),
               buf.rot.outerStride());
  cross_attn.q().Apply(buf.rot, buf.q, buf.gemm);
  cross_attn.k().Apply(*mem.tail_rotated, buf.tail_k, buf.gemm);
  cross_attn.v().Apply(*mem.tail, buf.tail_v, buf.gemm);
  ops::MultiHeadAttention(buf.q, *mem.music_keys, *mem.music_values, buf.tail_k, buf.tail_v,
                          num_heads, buf.cross_scores, buf.attn, buf.gemm);
  cross_attn.out_proj.Apply(buf.attn, buf.sub, buf.gemm);
  FilmResidual(1, film_in, h, buf);
  // Feed-forward.
  norm3.Apply(h, buf.xn);
  linear1.Apply(buf.xn, buf.ff, buf.gemm, /*gelu=*/true);  // GELU fused into the GEMM
  linear2.Apply(buf.ff, buf.sub, buf.gemm);
  FilmResidual(2, film_in, h, buf);
}

void FilmDecoderLayer::Forward(MatrixRef h, const ConstRowVectorMap& film_in,
                               const CrossMemory& mem, const RotaryTable& rotary,
                               LayerBuffers& buf) const {
  Forward(h, film_in, mem, rotary, buf, [](const char*, const MatrixRM&) {});
}

}  // namespace lodge::nn
