#include "tests/nn/memory_bundle.h"

#include <cmath>
#include <filesystem>
#include <random>

#include "common/base/npy.h"

namespace lodge::nn_testing {
namespace {

std::string ShapeString(const std::vector<int64_t>& shape) {
  std::string s = "(";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + (shape.size() == 1 ? ",)" : ")");
}

}  // namespace

void MemoryBundle::Add(const std::string& name, std::vector<int64_t> shape,
                       std::vector<float> values) {
  tensors_[name] = Entry{std::move(shape), std::move(values)};
}

Status MemoryBundle::AddNpyDir(const std::string& dir) {
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string file = entry.path().filename().string();
    if (file.size() < 5 || file.substr(file.size() - 4) != ".npy") continue;
    LODGE_ASSIGN_OR_RETURN(NpyArray a, ReadNpy(entry.path().string()));
    if (a.dtype != NpyDtype::kFloat32) return InvalidArgumentError(file + ": not float32");
    const float* p = a.data<float>();
    Add(file.substr(0, file.size() - 4), a.shape, std::vector<float>(p, p + a.num_elements()));
  }
  if (ec) return NotFoundError("cannot list " + dir + ": " + ec.message());
  return OkStatus();
}

StatusOr<bundle::ConstTensor> MemoryBundle::Tensor(const std::string& name,
                                                   const std::vector<int64_t>& shape) const {
  auto it = tensors_.find(name);
  if (it == tensors_.end()) return NotFoundError("bundle has no tensor " + name);
  if (it->second.shape != shape) {
    return InvalidArgumentError("bundle tensor " + name + " has shape " +
                                ShapeString(it->second.shape) + ", expected " +
                                ShapeString(shape));
  }
  return bundle::ConstTensor{name, it->second.shape, it->second.values.data()};
}

std::vector<std::string> MemoryBundle::TensorNames() const {
  std::vector<std::string> names;
  for (const auto& [name, entry] : tensors_) names.push_back(name);
  return names;
}

bundle::BundleConfig FullSizeConfig() {
  bundle::BundleConfig c;
  c.global = bundle::NetworkConfig{139, 512, 1024, 8, 8, 2, 35, 1024, 0, 0, 0};
  c.local = bundle::NetworkConfig{139, 512, 1024, 9, 8, 2, 35, 256, 16, 256, 48};
  return c;
}

bundle::BundleConfig TinyConfig() {
  bundle::BundleConfig c;
  c.global = bundle::NetworkConfig{139, 64, 128, 8, 4, 2, 35, 1024, 0, 0, 0};
  c.local = bundle::NetworkConfig{139, 64, 128, 9, 4, 2, 35, 256, 16, 256, 48};
  return c;
}

void AddRandomNetwork(MemoryBundle& bundle, const std::string& prefix,
                      const bundle::NetworkConfig& c, bool local, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
  const int64_t d = c.latent_dim;
  auto uniform = [&](const std::string& name, std::vector<int64_t> shape, float scale) {
    int64_t n = 1;
    for (int64_t s : shape) n *= s;
    std::vector<float> v(n);
    for (float& x : v) x = scale * unit(rng);
    bundle.Add(prefix + name, std::move(shape), std::move(v));
  };
  auto linear = [&](const std::string& name, int64_t out, int64_t in) {
    const float bound = 1.0f / std::sqrt(static_cast<float>(in));
    uniform(name + ".weight", {out, in}, bound);
    uniform(name + ".bias", {out}, bound);
  };
  auto norm = [&](const std::string& name) {
    std::vector<float> w(d);
    for (float& x : w) x = 1.0f + 0.1f * unit(rng);
    bundle.Add(prefix + name + ".weight", {d}, std::move(w));
    uniform(name + ".bias", {d}, 0.1f);
  };
  auto attention = [&](const std::string& name) {
    const float bound = 1.0f / std::sqrt(static_cast<float>(d));
    uniform(name + ".in_proj_weight", {3 * d, d}, bound);
    uniform(name + ".in_proj_bias", {3 * d}, 0.1f);
    linear(name + ".out_proj", d, d);
  };
  std::vector<float> freqs(d / 2);
  for (int64_t i = 0; i < d / 2; ++i) {
    freqs[i] = static_cast<float>(std::pow(10000.0, -2.0 * static_cast<double>(i) / d));
  }
  bundle.Add(prefix + "rotary.freqs", {d / 2}, freqs);
  uniform("null_cond_embed", {1, c.seq_len, d}, 1.0f);
  uniform("null_cond_hidden", {1, d}, 1.0f);
  linear("time_mlp.1", 4 * d, d);
  linear("to_time_cond.0", d, 4 * d);
  linear("to_time_tokens.0", 2 * d, 4 * d);
  norm("norm_cond");
  linear("input_projection", d, c.nfeats);
  linear("cond_projection", d, c.cond_dim);
  norm("non_attn_cond_projection.0");
  linear("non_attn_cond_projection.1", d, d);
  linear("non_attn_cond_projection.3", d, d);
  for (int i = 0; i < c.num_encoder_layers; ++i) {
    const std::string p = "cond_encoder." + std::to_string(i);
    bundle.Add(prefix + p + ".rotary.freqs", {d / 2}, freqs);
    attention(p + ".self_attn");
    linear(p + ".linear1", c.ff_size, d);
    linear(p + ".linear2", d, c.ff_size);
    norm(p + ".norm1");
    norm(p + ".norm2");
  }
  for (int i = 0; i < c.num_layers; ++i) {
    const std::string p = "seqTransDecoder.stack." + std::to_string(i);
    bundle.Add(prefix + p + ".rotary.freqs", {d / 2}, freqs);
    attention(p + ".self_attn");
    attention(p + ".multihead_attn");
    linear(p + ".linear1", c.ff_size, d);
    linear(p + ".linear2", d, c.ff_size);
    norm(p + ".norm1");
    norm(p + ".norm2");
    norm(p + ".norm3");
    for (int k = 1; k <= 3; ++k) linear(p + ".film" + std::to_string(k) + ".block.1", 2 * d, d);
  }
  linear("final_layer", c.nfeats, d);
  if (local) {
    linear("mapping.shared.0", d, c.style_dim);
    linear("mapping.shared.2", d, d);
    for (int g = 0; g < c.num_genres; ++g) {
      linear("mapping.unshared." + std::to_string(g) + ".0", d, d);
      linear("mapping.unshared." + std::to_string(g) + ".2", d, d);
    }
    norm("refine_norm_cond1");
    linear("refine_input_projection1", d, c.nfeats);
    linear("refine_final_layer1", c.nfeats, d);
    linear("refine_cond_projection1", d, c.refine_cond_dim);
  }
}

}  // namespace lodge::nn_testing
