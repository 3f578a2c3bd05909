#include "common/nn/models/decoder_core.h"

#include <algorithm>
#include <atomic>
#include <cstring>
#include <string>
#include <utility>

#include "common/base/check.h"
#include "common/nn/ops/activations.h"
#include "common/nn/ops/gemm.h"
#include "common/nn/ops/intra_op_pool.h"
#include "common/nn/ops/sinusoidal.h"

namespace lodge::nn {
namespace {

Status CheckConfig(const bundle::NetworkConfig& c, const std::string& net, bool local) {
  auto bad = [&](const std::string& field, int value) {
    return InvalidArgumentError("bundle config " + net + "." + field + " = " +
                                std::to_string(value) + " is not usable by the " + net +
                                " network");
  };
  if (c.nfeats <= 0) return bad("nfeats", c.nfeats);
  if (c.latent_dim < 4 || c.latent_dim % 2 != 0) return bad("latent_dim", c.latent_dim);
  if (c.num_heads <= 0 || c.latent_dim % c.num_heads != 0) return bad("num_heads", c.num_heads);
  if (c.ff_size <= 0) return bad("ff_size", c.ff_size);
  if (c.num_layers <= 0) return bad("num_layers", c.num_layers);
  if (c.num_encoder_layers < 0) return bad("num_encoder_layers", c.num_encoder_layers);
  if (c.cond_dim <= 0) return bad("cond_dim", c.cond_dim);
  if (c.seq_len <= 0) return bad("seq_len", c.seq_len);
  if (local) {
    if (c.num_genres <= 0) return bad("num_genres", c.num_genres);
    if (c.style_dim <= 0) return bad("style_dim", c.style_dim);
  }
  return OkStatus();
}

void Observe(const Observer* observer, std::string_view name, const MatrixRM& m) {
  if (observer != nullptr && *observer)
    (*observer)(name, ConstMatrixMap(m.data(), m.rows(), m.cols()));
}
void Observe(const Observer* observer, std::string_view name, const float* data, int rows,
             int cols) {
  if (observer != nullptr && *observer) (*observer)(name, ConstMatrixMap(data, rows, cols));
}

}  // namespace

Status DecoderCore::Load(const bundle::Bundle& bundle, Kind kind,
                         std::shared_ptr<const bundle::Bundle> keep_alive,
                         ops::Precision precision) {
  kind_ = kind;
  const bool local = kind == Kind::kLocal;
  const std::string net = local ? "local" : "global";
  prefix_ = net + ".";
  config_ = local ? bundle.config().local : bundle.config().global;
  keep_alive_ = std::move(keep_alive);
  LODGE_RETURN_IF_ERROR(CheckConfig(config_, net, local));
  const bundle::NetworkConfig& c = config_;
  const int d = c.latent_dim;
  const std::string& p = prefix_;

  LODGE_ASSIGN_OR_RETURN(const float* freqs, LoadTensor(bundle, p + "rotary.freqs", {d / 2}));
  // Rotary positions: queries 0..rows-1 (rows <= seq_len), memory 0..seq_len+n_tail-1.
  rotary_ = RotaryTable(freqs, d, c.seq_len + num_tail());

  LODGE_ASSIGN_OR_RETURN(time_mlp_, Linear::Load(bundle, p + "time_mlp.1", 4 * d, d));
  LODGE_ASSIGN_OR_RETURN(to_time_cond_, Linear::Load(bundle, p + "to_time_cond.0", d, 4 * d));
  LODGE_ASSIGN_OR_RETURN(to_time_tokens_,
                         Linear::Load(bundle, p + "to_time_tokens.0", kNumTimeTokens * d, 4 * d));
  LODGE_ASSIGN_OR_RETURN(input_projection_,
                         Linear::Load(bundle, p + "input_projection", d, c.nfeats));
  LODGE_ASSIGN_OR_RETURN(cond_projection_,
                         Linear::Load(bundle, p + "cond_projection", d, c.cond_dim));
  LODGE_ASSIGN_OR_RETURN(norm_cond_, LayerNorm::Load(bundle, p + "norm_cond", d));
  LODGE_ASSIGN_OR_RETURN(pooled_norm_,
                         LayerNorm::Load(bundle, p + "non_attn_cond_projection.0", d));
  LODGE_ASSIGN_OR_RETURN(pooled_l1_, Linear::Load(bundle, p + "non_attn_cond_projection.1", d, d));
  LODGE_ASSIGN_OR_RETURN(pooled_l3_, Linear::Load(bundle, p + "non_attn_cond_projection.3", d, d));
  encoder_.clear();
  for (int i = 0; i < c.num_encoder_layers; ++i) {
    LODGE_ASSIGN_OR_RETURN(EncoderLayer layer,
                           EncoderLayer::Load(bundle, p + "cond_encoder." + std::to_string(i), d,
                                              c.ff_size, c.num_heads));
    encoder_.push_back(layer);
  }
  decoder_.clear();
  for (int i = 0; i < c.num_layers; ++i) {
    LODGE_ASSIGN_OR_RETURN(
        FilmDecoderLayer layer,
        FilmDecoderLayer::Load(bundle, p + "seqTransDecoder.stack." + std::to_string(i), d,
                               c.ff_size, c.num_heads));
    decoder_.push_back(layer);
  }
  LODGE_ASSIGN_OR_RETURN(final_layer_, Linear::Load(bundle, p + "final_layer", c.nfeats, d));
  if (local) {
    LODGE_ASSIGN_OR_RETURN(mapping_shared0_,
                           Linear::Load(bundle, p + "mapping.shared.0", d, c.style_dim));
    LODGE_ASSIGN_OR_RETURN(mapping_shared2_, Linear::Load(bundle, p + "mapping.shared.2", d, d));
    mapping_heads_.clear();
    for (int g = 0; g < c.num_genres; ++g) {
      const std::string h = p + "mapping.unshared." + std::to_string(g);
      MappingHead head;
      LODGE_ASSIGN_OR_RETURN(head.l0, Linear::Load(bundle, h + ".0", d, d));
      LODGE_ASSIGN_OR_RETURN(head.l2, Linear::Load(bundle, h + ".2", d, d));
      mapping_heads_.push_back(head);
    }
    LODGE_ASSIGN_OR_RETURN(refine_input_,
                           Linear::Load(bundle, p + "refine_input_projection1", d, c.nfeats));
    LODGE_ASSIGN_OR_RETURN(refine_final_,
                           Linear::Load(bundle, p + "refine_final_layer1", c.nfeats, d));
  }

  if (precision == ops::Precision::kBf16) {
    LODGE_RETURN_IF_ERROR(ops::CheckPrecisionSupported(precision));
    ConvertWeightsToBf16(bundle);
  }

  // The unconditional context: null_cond_embed as the music tokens, null_cond_hidden as the
  // FiLM addend (the pooled projection of null_cond_embed is kept for the observer only).
  LODGE_ASSIGN_OR_RETURN(const float* null_embed,
                         LoadTensor(bundle, p + "null_cond_embed", {1, c.seq_len, d}));
  LODGE_ASSIGN_OR_RETURN(const float* null_hidden,
                         LoadTensor(bundle, p + "null_cond_hidden", {1, d}));
  const MatrixRM null_tokens = ConstMatrixMap(null_embed, c.seq_len, d);
  FillContext(null_tokens, null_context_);
  null_context_.film_hidden_ = ConstRowVectorMap(null_hidden, d);
  return OkStatus();
}

void DecoderCore::ConvertWeightsToBf16(const bundle::Bundle& bundle) {
  std::vector<Linear*> dense = {&input_projection_, &cond_projection_, &final_layer_};
  if (kind_ == Kind::kLocal) {
    dense.push_back(&refine_input_);
    dense.push_back(&refine_final_);
  }
  for (EncoderLayer& l : encoder_) {
    for (Linear* x : {&l.self_attn.in_proj, &l.self_attn.out_proj, &l.linear1, &l.linear2}) {
      dense.push_back(x);
    }
  }
  for (FilmDecoderLayer& l : decoder_) {
    for (Linear* x : {&l.self_attn.in_proj, &l.self_attn.out_proj, &l.cross_attn.in_proj,
                      &l.cross_attn.out_proj, &l.linear1, &l.linear2}) {
      dense.push_back(x);
    }
  }
  size_t total = 0;
  for (const Linear* x : dense) total += static_cast<size_t>(x->out) * x->in;
  bf16_weights_.assign(total, 0);
  size_t offset = 0;
  packed_weights_.reserve(dense.size());  // Linear::weight_packed points into it
  for (Linear* x : dense) {
    const size_t n = static_cast<size_t>(x->out) * x->in;
    ops::ConvertToBf16(x->weight, static_cast<int64_t>(n), bf16_weights_.data() + offset);
    bundle.ReleasePages(x->weight, n * sizeof(float));
    x->weight_bf16 = bf16_weights_.data() + offset;
    packed_weights_.push_back(ops::PackedBf16Weight::Pack(x->weight_bf16, x->out, x->in));
    if (!packed_weights_.back().empty()) x->weight_packed = &packed_weights_.back();
    offset += n;
  }
}

void DecoderCore::FillContext(const MatrixRM& tokens, MusicContext& ctx) const {
  static std::atomic<uint64_t> next_id{1};  // process-unique context ids (the step cache key)
  ctx.id_ = next_id.fetch_add(1, std::memory_order_relaxed);
  const int d = config_.latent_dim;
  const int lc = static_cast<int>(tokens.rows());
  // c_hid = Linear(SiLU(Linear(LN(mean over tokens)))).
  ops::GemmWorkspace ws;
  MatrixRM pooled = tokens.colwise().mean();
  pooled_norm_.Apply(pooled, pooled);
  MatrixRM hidden(1, d);
  pooled_l1_.Apply(pooled, hidden, ws);
  ops::SiluInPlace(hidden.data(), hidden.size());
  MatrixRM projected(1, d);
  pooled_l3_.Apply(hidden, projected, ws);
  ctx.pooled_projection_ = projected.row(0);
  ctx.film_hidden_ = ctx.pooled_projection_;
  // LN_cond is per token: the music rows of the memory are step-invariant.
  ctx.memory_music_.resize(lc, d);
  norm_cond_.Apply(tokens, ctx.memory_music_);
  ctx.keys_.resize(decoder_.size());
  ctx.values_.resize(decoder_.size());
  for (size_t i = 0; i < decoder_.size(); ++i) {
    decoder_[i].MusicKeysValues(ctx.memory_music_, rotary_, ctx.keys_[i], ctx.values_[i], ws);
  }
}

MusicContext DecoderCore::EncodeMusic(ConstMatrixMap music, const Observer* observer) const {
  const bundle::NetworkConfig& c = config_;
  LODGE_CHECK(music.rows() == c.seq_len && music.cols() == c.cond_dim,
              "%s EncodeMusic: music is (%ld, %ld), the network needs (%d, %d)", prefix_.c_str(),
              static_cast<long>(music.rows()), static_cast<long>(music.cols()), c.seq_len,
              c.cond_dim);
  const int d = c.latent_dim;
  MatrixRM tokens(c.seq_len, d);
  LayerBuffers buf;
  cond_projection_.Apply(music, tokens, buf.gemm);
  buf.Resize(c.seq_len, d, c.ff_size, /*memory_rows=*/0, /*tail_rows=*/0);
  for (const EncoderLayer& layer : encoder_) layer.Forward(tokens, rotary_, buf);
  Observe(observer, "cond_encoder", tokens);
  MusicContext ctx;
  FillContext(tokens, ctx);
  Observe(observer, "non_attn_cond_projection", ctx.pooled_projection_.data(), 1, d);
  return ctx;
}

void DecoderCore::TimeRows(const int* ts, int m, MatrixRM& emb, MatrixRM& hidden, MatrixRM& vec,
                           MatrixRM& tokens, ops::GemmWorkspace& ws) const {
  const int d = config_.latent_dim;
  for (int r = 0; r < m; ++r) ops::SinusoidalTimestepEmbedding(ts[r], d, emb.row(r).data());
  time_mlp_.Apply(emb, hidden, ws);
  ops::MishInPlace(hidden.data(), hidden.size());
  to_time_cond_.Apply(hidden, vec, ws);
  to_time_tokens_.Apply(hidden, tokens, ws);
}

void DecoderCore::FilmRows(const MatrixRM& vec, const MusicContext& ctx, MatrixRM& film_in,
                           MatrixRef film, ops::GemmWorkspace& ws) const {
  const int d = config_.latent_dim;
  film_in = vec.rowwise() + ctx.film_hidden_;
  ops::MishInPlace(film_in.data(), film_in.size());
  for (size_t i = 0; i < decoder_.size(); ++i) {
    decoder_[i].FilmVectors(film_in, film.middleCols(static_cast<Eigen::Index>(i) * 6 * d, 6 * d),
                            ws);
  }
}

void DecoderCore::PrepareSteps(const std::vector<int>& timesteps,
                               const std::vector<const MusicContext*>& contexts,
                               DecoderScratch& s) const {
  const int m = static_cast<int>(timesteps.size());
  const int nc = static_cast<int>(contexts.size());
  LODGE_CHECK(static_cast<int64_t>(m) * nc <= kMaxStepCacheEntries,
              "%s PrepareSteps: %d timesteps x %d contexts > %d entries", prefix_.c_str(), m, nc,
              kMaxStepCacheEntries);
  s.step_keys_.clear();
  if (m == 0 || nc == 0) return;
  const int d = config_.latent_dim;
  ops::GemmWorkspace& ws = s.layer_.gemm;
  MatrixRM emb(m, d), hidden(m, 4 * d), vec(m, d), tokens(m, kNumTimeTokens * d), film_in(m, d);
  TimeRows(timesteps.data(), m, emb, hidden, vec, tokens, ws);
  s.step_tokens_.resize(static_cast<Eigen::Index>(m) * nc, kNumTimeTokens * d);
  s.step_film_.resize(static_cast<Eigen::Index>(m) * nc, s.film_.cols());
  for (int c = 0; c < nc; ++c) {
    const MusicContext& ctx = contexts[c] != nullptr ? *contexts[c] : null_context_;
    LODGE_CHECK(ctx.seq_len() == config_.seq_len, "%s PrepareSteps: context from another network",
                prefix_.c_str());
    FilmRows(vec, ctx, film_in, s.step_film_.middleRows(static_cast<Eigen::Index>(c) * m, m), ws);
    s.step_tokens_.middleRows(static_cast<Eigen::Index>(c) * m, m) = tokens;
    for (int r = 0; r < m; ++r) s.step_keys_.push_back({timesteps[r], ctx.id_});
  }
}

DecoderScratch DecoderCore::NewScratch(int rows, int threads, ops::GemmBackend backend) const {
  const bundle::NetworkConfig& c = config_;
  LODGE_CHECK(rows >= 1 && rows <= c.seq_len, "%s NewScratch: rows %d not in [1, %d]",
              prefix_.c_str(), rows, c.seq_len);
  const int d = c.latent_dim;
  const int tail = num_tail();
  DecoderScratch s;
  s.rows_ = rows;
  s.h_.resize(rows, d);
  s.layer_.gemm = ops::GemmWorkspace(std::max(1, threads), backend);
  s.layer_.Resize(rows, d, c.ff_size, c.seq_len + tail, tail);
  s.tail_raw_.resize(tail, d);
  s.tail_.resize(tail, d);
  s.tail_rot_.resize(tail, d);
  s.full_memory_.resize(c.seq_len + tail, d);
  s.t_emb_.resize(1, d);
  s.t_hidden_.resize(1, 4 * d);
  s.t_vec_.resize(1, d);
  s.t_tokens_.resize(1, kNumTimeTokens * d);
  s.film_in_.resize(1, d);
  s.film_.resize(1, static_cast<Eigen::Index>(decoder_.size()) * 6 * d);
  s.style_a_.resize(d);
  s.style_b_.resize(d);
  s.y_.resize(rows, c.nfeats);
  s.refine_.resize(kind_ == Kind::kLocal ? rows : 0, d);
  s.prefix_.x_t.resize(rows, c.nfeats);
  s.prefix_.h.resize(rows, d);
  s.prefix_.sub.resize(rows, d);
  if (bf16()) {
    const size_t n = decoder_.size() * static_cast<size_t>(c.seq_len + tail) * d;
    for (DecoderScratch::CrossKv& e : s.cross_kv_) {
      e.k.assign(n, 0);
      e.v.assign(n, 0);
    }
  }
  return s;
}

DecoderScratch::CrossKv& DecoderCore::CrossKvFor(const MusicContext& ctx, DecoderScratch& s) const {
  for (int e = 0; e < 2; ++e) {
    if (s.cross_kv_[e].context == ctx.id_) {
      s.cross_kv_last_ = e;
      return s.cross_kv_[e];
    }
  }
  s.cross_kv_last_ ^= 1;  // the entry not used last
  DecoderScratch::CrossKv& kv = s.cross_kv_[s.cross_kv_last_];
  const int d = config_.latent_dim, lc = config_.seq_len;
  const size_t layer = static_cast<size_t>(lc + num_tail()) * d;
  const int64_t music = static_cast<int64_t>(lc) * d;
  s.layer_.gemm.pool().Run(static_cast<int>(2 * decoder_.size()), [&](int task, int) {
    const size_t i = static_cast<size_t>(task / 2);
    if (task % 2 == 0) {
      ops::ConvertToBf16(ctx.keys_[i].data(), music, kv.k.data() + i * layer);
    } else {
      ops::ConvertToBf16(ctx.values_[i].data(), music, kv.v.data() + i * layer);
    }
  });
  kv.context = ctx.id_;
  return kv;
}

void DecoderCore::Forward(ConstMatrixMap x_t, int t, const MusicContext* music,
                          const float* style_noise, int genre, DecoderScratch& s,
                          MatrixMap out) const {
  const bundle::NetworkConfig& c = config_;
  const int d = c.latent_dim;
  const int rows = s.rows_;
  const bool local = kind_ == Kind::kLocal;
  LODGE_CHECK(x_t.rows() == rows && x_t.cols() == c.nfeats,
              "%s Forward: x_t (%ld, %ld), need (%d, %d)", prefix_.c_str(),
              static_cast<long>(x_t.rows()), static_cast<long>(x_t.cols()), rows, c.nfeats);
  LODGE_CHECK(out.rows() == rows && out.cols() == c.nfeats, "%s Forward: out shape",
              prefix_.c_str());
  LODGE_CHECK(out.data() != x_t.data(), "%s Forward: out aliases x_t", prefix_.c_str());
  LODGE_CHECK(!local || (style_noise != nullptr && genre >= 0 && genre < c.num_genres),
              "local Forward: genre %d not in [0, %d) or no style noise", genre, c.num_genres);
  const MusicContext& ctx = music != nullptr ? *music : null_context_;
  LODGE_CHECK(ctx.seq_len() == c.seq_len && ctx.keys_.size() == decoder_.size(),
              "%s Forward: music context from another network", prefix_.c_str());
  const Observer* obs = s.observer_ ? &s.observer_ : nullptr;

  ops::GemmWorkspace& ws = s.layer_.gemm;
  // h = input_projection(x_t) and layer 0's self-attention sublayer depend on x_t alone (the
  // music, time and style enter from layer 0's FiLM and cross-attention on). The two passes of
  // a guided step (uncond, cond) share x_t, so the second one takes both from the first: only
  // when x_t is bit for bit the same, so the result is the same bits as computing them.
  const bool reuse_prefix = obs == nullptr && s.prefix_.core == this &&
                            std::memcmp(s.prefix_.x_t.data(), x_t.data(),
                                        sizeof(float) * static_cast<size_t>(x_t.size())) == 0;
  if (reuse_prefix) {
    std::memcpy(s.h_.data(), s.prefix_.h.data(), sizeof(float) * s.h_.size());
    std::memcpy(s.layer_.sub.data(), s.prefix_.sub.data(), sizeof(float) * s.layer_.sub.size());
  } else {
    input_projection_.Apply(x_t, s.h_, ws);
    Observe(obs, "input_projection", s.h_);
  }

  // Time: h_t = Mish(time_mlp.1(sinusoid(t))); t_vec; two time tokens; FiLM input
  // Mish(t_vec + c_hid) and every layer's FiLM vectors: from the step cache when prepared.
  const float* t_tokens = nullptr;
  const float* film = nullptr;
  if (obs == nullptr) {
    for (size_t e = 0; e < s.step_keys_.size(); ++e) {
      if (s.step_keys_[e].t == t && s.step_keys_[e].context == ctx.id_) {
        t_tokens = s.step_tokens_.row(static_cast<Eigen::Index>(e)).data();
        film = s.step_film_.row(static_cast<Eigen::Index>(e)).data();
        break;
      }
    }
  }
  if (film == nullptr) {
    TimeRows(&t, 1, s.t_emb_, s.t_hidden_, s.t_vec_, s.t_tokens_, ws);
    Observe(obs, "time_mlp", s.t_hidden_);
    Observe(obs, "to_time_cond", s.t_vec_);
    Observe(obs, "to_time_tokens", s.t_tokens_.data(), kNumTimeTokens, d);
    FilmRows(s.t_vec_, ctx, s.film_in_, s.film_, ws);
    t_tokens = s.t_tokens_.data();
    film = s.film_.data();
  }
  Observe(obs, "non_attn_cond_projection", ctx.pooled_projection_.data(), 1, d);

  // Memory tail rows: time tokens (| style token head_genre(shared(z))).
  for (int r = 0; r < kNumTimeTokens; ++r) {
    s.tail_raw_.row(r) = ConstRowVectorMap(t_tokens + static_cast<ptrdiff_t>(r) * d, d);
  }
  if (local) {
    // MappingNet: four one-row products through the GEMM library (fp32; a one-row Dense runs
    // its tiles on this thread), GELU in between.
    const ConstMatrixMap z(style_noise, 1, c.style_dim);
    MatrixMap a(s.style_a_.data(), 1, d), b(s.style_b_.data(), 1, d);
    mapping_shared0_.Apply(z, a, ws);
    ops::GeluInPlace(s.style_a_.data(), d);
    mapping_shared2_.Apply(a, b, ws);
    ops::GeluInPlace(s.style_b_.data(), d);
    const MappingHead& head = mapping_heads_[genre];
    head.l0.Apply(b, a, ws);
    ops::GeluInPlace(s.style_a_.data(), d);
    auto style = s.tail_raw_.row(kNumTimeTokens);
    head.l2.Apply(a, MatrixMap(style.data(), 1, d), ws);
    Observe(obs, "mapping", style.data(), 1, d);
  }
  norm_cond_.Apply(s.tail_raw_, s.tail_);
  rotary_.Apply(s.tail_.data(), d, num_tail(), c.seq_len, s.tail_rot_.data(), d);
  if (obs != nullptr) {
    s.full_memory_.topRows(c.seq_len) = ctx.memory_music_;
    s.full_memory_.bottomRows(num_tail()) = s.tail_;
    Observe(obs, "norm_cond", s.full_memory_);
  }

  DecoderScratch::CrossKv* kv = bf16() ? &CrossKvFor(ctx, s) : nullptr;
  const size_t kv_layer = static_cast<size_t>(c.seq_len + num_tail()) * d;
  for (size_t i = 0; i < decoder_.size(); ++i) {
    CrossMemory mem{&ctx.keys_[i], &ctx.values_[i], &s.tail_, &s.tail_rot_};
    if (kv != nullptr) {
      mem.keys_bf16 = kv->k.data() + i * kv_layer;
      mem.values_bf16 = kv->v.data() + i * kv_layer;
    }
    const float* layer_film = film + i * 6 * static_cast<size_t>(d);
    if (obs == nullptr && i == 0) {
      if (!reuse_prefix) {
        decoder_[0].SelfAttentionPart(s.h_, rotary_, s.layer_);
        s.prefix_.core = this;
        std::memcpy(s.prefix_.x_t.data(), x_t.data(), sizeof(float) * x_t.size());
        std::memcpy(s.prefix_.h.data(), s.h_.data(), sizeof(float) * s.h_.size());
        std::memcpy(s.prefix_.sub.data(), s.layer_.sub.data(), sizeof(float) * s.layer_.sub.size());
      }
      decoder_[0].CrossAndFeedForward(s.h_, layer_film, mem, rotary_, s.layer_);
    } else if (obs == nullptr) {
      decoder_[i].Forward(s.h_, layer_film, mem, rotary_, s.layer_);
    } else {
      const std::string layer = "seqTransDecoder.stack." + std::to_string(i);
      decoder_[i].Forward(
          s.h_, layer_film, mem, rotary_, s.layer_,
          [&](const char* what, const MatrixRM& m) { Observe(obs, layer + "." + what, m); });
      Observe(obs, layer, s.h_);
    }
  }
  Observe(obs, "seqTransDecoder", s.h_);

  if (!local) {
    final_layer_.Apply(s.h_, out, ws);
    Observe(obs, "final_layer", out.data(), rows, c.nfeats);
    return;
  }
  final_layer_.Apply(s.h_, s.y_, ws);
  Observe(obs, "final_layer", s.y_);
  refine_input_.Apply(s.y_, s.refine_, ws);
  Observe(obs, "refine_input_projection1", s.refine_);
  refine_final_.Apply(s.refine_, out, ws);
  out += s.y_;
}

}  // namespace lodge::nn
