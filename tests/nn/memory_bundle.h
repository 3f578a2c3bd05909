// Test support: an in-memory bundle::Bundle (tensors held in std::vector<float>), so tests can
// remove or reshape single tensors (error paths) without writing files. Golden tests use
// bundles produced by the bundle library's converter (tiny_bundle.h). Not thread-safe while tensors
// are being added; immutable (and shareable) afterwards.
#ifndef LODGE_TESTS_NN_MEMORY_BUNDLE_H_
#define LODGE_TESTS_NN_MEMORY_BUNDLE_H_

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/bundle/bundle.h"
#include "common/convert/bundle_writer.h"

namespace lodge::nn_testing {

class MemoryBundle : public bundle::Bundle {
 public:
  explicit MemoryBundle(bundle::BundleConfig config) : config_(std::move(config)) {}

  void Add(const std::string& name, std::vector<int64_t> shape, std::vector<float> values);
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

// Holds `contents` (e.g. bundle::MakeRandomBundle) with the shapes of the bundle's tensor-name
// table (bundle::RequiredBundleTensors); errors name a tensor whose element count does not fit.
StatusOr<std::shared_ptr<MemoryBundle>> MemoryBundleFromContents(
    const bundle::BundleContents& contents);

}  // namespace lodge::nn_testing

#endif  // LODGE_TESTS_NN_MEMORY_BUNDLE_H_
