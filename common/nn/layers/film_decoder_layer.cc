#include "common/nn/layers/film_decoder_layer.h"

#include "common/base/check.h"
#include "common/nn/ops/activations.h"
#include "common/nn/ops/attention.h"
#include "common/nn/ops/film_residual.h"
#include "common/nn/ops/intra_op_pool.h"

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

void FilmDecoderLayer::FilmVectors(const ConstMatrixRef& film_in, MatrixRef out,
                                   ops::GemmWorkspace& ws) const {
  const int d2 = film[0].out;
  for (int k = 0; k < 3; ++k) film[k].Apply(film_in, out.middleCols(k * d2, d2), ws);
}

void FilmDecoderLayer::SelfAttentionPart(MatrixRef h, const RotaryTable& rotary,
                                         LayerBuffers& buf) const {
  SelfAttention(self_attn, norm1, rotary, num_heads, h, buf);
}

namespace {

// Rows [r0, r1): h += (1 + scale) * sub + shift (the FiLM residual of block k, film = the
// block's [scale | shift]); then, if `norm` is set, xn = norm(h) and, if `rotary` is set,
// rot = rotary(xn) at positions r0.. (the next sublayer's inputs, while the rows are in cache).
void FilmRowsThen(const float* film, const LayerNorm* norm, const RotaryTable* rotary, int64_t r0,
                  int64_t r1, MatrixRef h, LayerBuffers& buf) {
  const int64_t d = h.cols();
  ops::FilmResidualRows(h.row(r0).data(), h.outerStride(), buf.sub.row(r0).data(),
                        buf.sub.outerStride(), film, film + d, r1 - r0, d);
  if (norm == nullptr) return;
  norm->ApplyRows(h.row(r0).data(), h.outerStride(), r1 - r0, buf.xn.row(r0).data(),
                  buf.xn.outerStride());
  if (rotary == nullptr) return;
  rotary->Apply(buf.xn.row(r0).data(), buf.xn.outerStride(), static_cast<int>(r1 - r0),
                static_cast<int>(r0), buf.rot.row(r0).data(), buf.rot.outerStride());
}

void FilmThen(const float* film, const LayerNorm* norm, const RotaryTable* rotary, MatrixRef h,
              LayerBuffers& buf) {
  buf.gemm.pool().ForRowBlocks(h.rows(), kRowBlock, [&](int64_t r0, int64_t r1, int) {
    FilmRowsThen(film, norm, rotary, r0, r1, h, buf);
  });
}

}  // namespace

void FilmDecoderLayer::CrossAndFeedForward(MatrixRef h, const float* film_vectors,
                                           const CrossMemory& mem, const RotaryTable& rotary,
                                           LayerBuffers& buf) const {
  const int d2 = film[0].out;  // 2D: [scale | shift] of one FiLM block
  if (cross_attn.out_proj.precision() == ops::Precision::kBf16) {
    CrossAndFeedForwardBf16(h, film_vectors, mem, rotary, buf);
    return;
  }
  // FiLM 1, then the cross-attention input q = rot(LN2 h).
  FilmThen(film_vectors, &norm2, &rotary, h, buf);
  // Cross-attention: memory K/V = [cached music rows; tail rows].
  cross_attn.q().Apply(buf.rot, buf.q, buf.gemm);
  cross_attn.k().Apply(*mem.tail_rotated, buf.tail_k, buf.gemm);
  cross_attn.v().Apply(*mem.tail, buf.tail_v, buf.gemm);
  ops::MultiHeadAttention(buf.q, *mem.music_keys, *mem.music_values, buf.tail_k, buf.tail_v,
                          num_heads, buf.cross_slots.data(), buf.attn, buf.gemm);
  cross_attn.out_proj.Apply(buf.attn, buf.sub, buf.gemm);
  FilmThen(film_vectors + d2, &norm3, nullptr, h, buf);
  // Feed-forward.
  linear1.Apply(buf.xn, buf.ff, buf.gemm, /*gelu=*/true);  // GELU fused into the GEMM
  linear2.Apply(buf.ff, buf.sub, buf.gemm);
  FilmThen(film_vectors + 2 * d2, nullptr, nullptr, h, buf);
}

void FilmDecoderLayer::CrossAndFeedForwardBf16(MatrixRef h, const float* film_vectors,
                                               const CrossMemory& mem, const RotaryTable& rotary,
                                               LayerBuffers& buf) const {
  const int d2 = film[0].out;
  const int64_t rows = h.rows(), d = h.cols();
  const int64_t lc = mem.music_keys->rows(), tail = mem.tail->rows();
  LODGE_CHECK(mem.keys_bf16 != nullptr && mem.values_bf16 != nullptr,
              "bf16 cross-attention without the bf16 memory");
  // FiLM 1 and q = rot(LN2 h), in the tasks of the Q projection (ops::DenseBf16Rows).
  auto film1 = [&](int64_t r0, int64_t r1) {
    FilmRowsThen(film_vectors, &norm2, &rotary, r0, r1, h, buf);
  };
  const ops::DenseJob q = cross_attn.q().Bf16Job(buf.rot.data(), buf.rot.outerStride(), nullptr,
                                                 nullptr, 0, buf.q_bf16.data());
  ops::DenseBf16Rows(&q, 1, rows, ops::MakeRowPrologue(film1), buf.gemm);
  // The tail rows of the memory's K/V (the music rows are cached per window).
  cross_attn.k().ApplyBf16(mem.tail_rotated->data(), d, nullptr, nullptr, 0, mem.keys_bf16 + lc * d,
                           tail, buf.gemm);
  cross_attn.v().ApplyBf16(mem.tail->data(), d, nullptr, nullptr, 0, mem.values_bf16 + lc * d, tail,
                           buf.gemm);
  ops::MultiHeadAttentionBf16(buf.q_bf16.data(), d, mem.keys_bf16, d, mem.values_bf16, d, rows,
                              lc + tail, d, num_heads, buf.cross_slots.data(), buf.attn,
                              buf.attn_bf16.data(), buf.gemm);
  cross_attn.out_proj.ApplyBf16(nullptr, 0, buf.attn_bf16.data(), buf.sub.data(),
                                buf.sub.outerStride(), nullptr, rows, buf.gemm);
  // FiLM 2 and LN3 h in the tasks of the first feed-forward GEMM (GELU fused into it).
  auto film2 = [&](int64_t r0, int64_t r1) {
    FilmRowsThen(film_vectors + d2, &norm3, nullptr, r0, r1, h, buf);
  };
  const ops::DenseJob ff1 = linear1.Bf16Job(buf.xn.data(), buf.xn.outerStride(), nullptr, nullptr,
                                            0, buf.ff_bf16.data(), /*gelu=*/true);
  ops::DenseBf16Rows(&ff1, 1, rows, ops::MakeRowPrologue(film2), buf.gemm);
  linear2.ApplyBf16(nullptr, 0, buf.ff_bf16.data(), buf.sub.data(), buf.sub.outerStride(), nullptr,
                    rows, buf.gemm);
  FilmThen(film_vectors + 2 * d2, nullptr, nullptr, h, buf);
}

void FilmDecoderLayer::Forward(MatrixRef h, const float* film_vectors, const CrossMemory& mem,
                               const RotaryTable& rotary, LayerBuffers& buf) const {
  Forward(h, film_vectors, mem, rotary, buf, [](const char*, const MatrixRM&) {});
}

}  // namespace lodge::nn
