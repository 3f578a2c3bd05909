// Test/benchmark support: an in-memory bundle::Bundle (tensors held in std::vector<float>), and
// generators of networks with random weights under the official tensor names (spec §2.4).
// Used for the full-size preset test and the benchmark; golden tests use bundles produced by
// the bundle library's converter. Not thread-safe while tensors are being added; immutable
// (and shareable) afterwards.
#ifndef LODGE_TESTS_NN_MEMORY_BUNDLE_H_
#define LODGE_TESTS_NN_MEMORY_BUNDLE_H_

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/bundle/bundle.h"

namespace lodge::nn_testing {

class MemoryBundle : public bundle::Bundle {
 public:
  explicit MemoryBundle(bundle::BundleConfig config) : config_(std::move(config)) {}

  void Add(const std::string& name, std::vector<int64_t> shape, std::vector<float> values);
  // Adds every .npy file of `dir` as a tensor named after the file (without ".npy").
  Status AddNpyDir(const std::string& dir);
  void Remove(const std::string& name) { tensors_.erase(name); }

  const bundle::BundleConfig& config() const override { return config_; }
  bool untrained() const override { return true; }
  const std::string& model_hash() const override { return hash_; }
  const std::string& path() const override { return path_; }
  const std::string& provenance() const override { return provenance_; }
  bool Has(const std::string& name) const override { return tensors_.count(name) > 0; }
  StatusOr<bundle::ConstTensor> Tensor(const std::string& name,
                                       std::initializer_list<int64_t> shape) const override {
    return Tensor(name, std::vector<int64_t>(shape));
  }
  StatusOr<bundle::ConstTensor> Tensor(const std::string& name,
                                       const std::vector<int64_t>& shape) const override;
  std::vector<std::string> TensorNames() const override;

 private:
  struct Entry {
    std::vector<int64_t> shape;
    std::vector<float> values;
  };
  bundle::BundleConfig config_;
  std::map<std::string, Entry> tensors_;
  std::string hash_ = "memory";
  std::string path_ = "<memory>";
  std::string provenance_ = "{}";
};

// The full-size configuration (docs/architecture.md, "The bundle").
bundle::BundleConfig FullSizeConfig();
// The golden tiny models' configuration (golden README "Tiny models": latent 64, ff 128, 4 heads).
bundle::BundleConfig TinyConfig();

// Adds all tensors of one network ("global." or "local." prefix, per config) with random values:
// Linear weights uniform in +-1/sqrt(in) (torch's default range), biases likewise, LayerNorm
// weights 1 + 0.1 u, rotary.freqs exact, null embeddings uniform in +-1. Deterministic in seed.
void AddRandomNetwork(MemoryBundle& bundle, const std::string& prefix,
                      const bundle::NetworkConfig& config, bool local, uint64_t seed);

}  // namespace lodge::nn_testing

#endif  // LODGE_TESTS_NN_MEMORY_BUNDLE_H_
