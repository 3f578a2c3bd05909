#include "common/bundle/tensor_names.h"

namespace lodge::bundle {
namespace {

// Architecture multipliers (spec §2.1, §2.4).
constexpr int64_t kTimeMlpFactor = 4;  // time_mlp: Linear(D, 4D)
constexpr int64_t kTimeTokens = 2;     // to_time_tokens: Linear(4D, 2D) -> 2 tokens
constexpr int64_t kFilmFactor = 2;     // film block: Linear(D, 2D) -> (scale, shift)
constexpr int64_t kQkv = 3;            // in_proj_weight rows [W_q; W_k; W_v]

class SpecList {
 public:
  void Add(std::string name, std::vector<int64_t> shape, InitKind init = InitKind::kNormal) {
    specs_.push_back(TensorSpec{std::move(name), std::move(shape), init});
  }
  void Linear(const std::string& name, int64_t out, int64_t in) {
    Add(name + ".weight", {out, in});
    Add(name + ".bias", {out});
  }
  void LayerNorm(const std::string& name, int64_t d) {
    Add(name + ".weight", {d}, InitKind::kOnes);
    Add(name + ".bias", {d}, InitKind::kZeros);
  }
  void Attention(const std::string& name, int64_t d) {
    Add(name + ".in_proj_weight", {kQkv * d, d});
    Add(name + ".in_proj_bias", {kQkv * d});
    Linear(name + ".out_proj", d, d);
  }
  std::vector<TensorSpec> Take() { return std::move(specs_); }

 private:
  std::vector<TensorSpec> specs_;
};

}  // namespace

const char* NetworkPrefix(NetworkKind kind) {
  return kind == NetworkKind::kGlobal ? "global" : "local";
}

std::vector<TensorSpec> NetworkTensorSpecs(const NetworkConfig& c, NetworkKind kind) {
  const int64_t d = c.latent_dim;
  const int64_t rotary = d / 2;
  const bool local = kind == NetworkKind::kLocal;
  SpecList s;
  s.Add("null_cond_embed", {1, c.seq_len, d});
  s.Add("null_cond_hidden", {1, d});
  if (local) {
    // MappingNet(style_dim, D, num_genres): shared Linear-GELU-Linear-GELU, per-genre heads.
    s.Linear("mapping.shared.0", d, c.style_dim);
    s.Linear("mapping.shared.2", d, d);
    for (int g = 0; g < c.num_genres; ++g) {
      const std::string head = "mapping.unshared." + std::to_string(g);
      s.Linear(head + ".0", d, d);
      s.Linear(head + ".2", d, d);
    }
  }
  s.Add("rotary.freqs", {rotary}, InitKind::kRotaryFreqs);
  s.Linear("time_mlp.1", kTimeMlpFactor * d, d);
  s.Linear("to_time_cond.0", d, kTimeMlpFactor * d);
  s.Linear("to_time_tokens.0", kTimeTokens * d, kTimeMlpFactor * d);
  s.LayerNorm("norm_cond", d);
  if (local) s.LayerNorm("refine_norm_cond1", d);
  s.Linear("input_projection", d, c.nfeats);
  for (int i = 0; i < c.num_encoder_layers; ++i) {
    const std::string layer = "cond_encoder." + std::to_string(i);
    s.Attention(layer + ".self_attn", d);
    s.Linear(layer + ".linear1", c.ff_size, d);
    s.Linear(layer + ".linear2", d, c.ff_size);
    s.LayerNorm(layer + ".norm1", d);
    s.LayerNorm(layer + ".norm2", d);
    s.Add(layer + ".rotary.freqs", {rotary}, InitKind::kRotaryFreqs);
  }
  s.Linear("cond_projection", d, c.cond_dim);
  s.LayerNorm("non_attn_cond_projection.0", d);
  s.Linear("non_attn_cond_projection.1", d, d);
  s.Linear("non_attn_cond_projection.3", d, d);
  for (int i = 0; i < c.num_layers; ++i) {
    const std::string layer = "seqTransDecoder.stack." + std::to_string(i);
    s.Attention(layer + ".self_attn", d);
    s.Attention(layer + ".multihead_attn", d);
    s.Linear(layer + ".linear1", c.ff_size, d);
    s.Linear(layer + ".linear2", d, c.ff_size);
    s.LayerNorm(layer + ".norm1", d);
    s.LayerNorm(layer + ".norm2", d);
    s.LayerNorm(layer + ".norm3", d);
    for (const char* film : {".film1", ".film2", ".film3"}) {
      s.Linear(layer + film + ".block.1", kFilmFactor * d, d);
    }
    s.Add(layer + ".rotary.freqs", {rotary}, InitKind::kRotaryFreqs);
  }
  s.Linear("final_layer", c.nfeats, d);
  if (local) {
    s.Linear("refine_final_layer1", c.nfeats, d);
    s.Linear("refine_input_projection1", d, c.nfeats);
    s.Linear("refine_cond_projection1", d, c.refine_cond_dim);
  }
  return s.Take();
}

const std::vector<std::string>& ScheduleBufferNames() {
  static const std::vector<std::string>* const kNames =
      new std::vector<std::string>{"betas",
                                   "alphas_cumprod",
                                   "alphas_cumprod_prev",
                                   "sqrt_alphas_cumprod",
                                   "sqrt_one_minus_alphas_cumprod",
                                   "log_one_minus_alphas_cumprod",
                                   "sqrt_recip_alphas_cumprod",
                                   "sqrt_recipm1_alphas_cumprod",
                                   "posterior_variance",
                                   "posterior_log_variance_clipped",
                                   "posterior_mean_coef1",
                                   "posterior_mean_coef2",
                                   "p2_loss_weight"};
  return *kNames;
}

const std::vector<std::string>& NormalizerFieldNames() {
  static const std::vector<std::string>* const kNames =
      new std::vector<std::string>{"scale_", "min_", "data_min_", "data_max_", "data_range_"};
  return *kNames;
}

std::vector<TensorSpec> RequiredBundleTensors(const BundleConfig& config) {
  std::vector<TensorSpec> out;
  for (NetworkKind kind : {NetworkKind::kGlobal, NetworkKind::kLocal}) {
    const std::string prefix = std::string(NetworkPrefix(kind)) + ".";
    const NetworkConfig& net = kind == NetworkKind::kGlobal ? config.global : config.local;
    for (TensorSpec& t : NetworkTensorSpecs(net, kind)) {
      t.name = prefix + t.name;
      out.push_back(std::move(t));
    }
    for (const std::string& b : ScheduleBufferNames()) {
      out.push_back(TensorSpec{prefix + "diffusion." + b, {kScheduleSteps}, InitKind::kData});
    }
  }
  for (const std::string& f : NormalizerFieldNames()) {
    out.push_back(TensorSpec{"normalizer." + f, {config.global.nfeats}, InitKind::kData});
  }
  return out;
}

std::vector<TensorSpec> OptionalBundleTensors() {
  return {TensorSpec{kSkeletonTensorName, {kSkeletonJoints, 3}, InitKind::kData}};
}

std::string ShapeToString(const std::vector<int64_t>& shape) {
  std::string s = "(";
  for (size_t i = 0; i < shape.size(); ++i) {
    if (i) s += ", ";
    s += std::to_string(shape[i]);
  }
  if (shape.size() == 1) s += ",";
  return s + ")";
}

}  // namespace lodge::bundle
