// Bundle::Open: the mmap-backed loader (see bundle.h).
#include "common/bundle/bundle.h"

#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <map>
#include <mutex>
#include <set>
#include <utility>

#include "common/base/logging.h"
#include "common/base/mapped_file.h"
#include "common/base/sha256.h"
#include "common/bundle/config.h"
#include "common/bundle/format.h"
#include "common/bundle/safetensors.h"
#include "common/bundle/tensor_names.h"

namespace lodge::bundle {
namespace {

class MappedBundle final : public Bundle {
 public:
  MappedBundle(MappedFile file, BundleConfig config, bool untrained, std::string provenance,
               std::map<std::string, ConstTensor> tensors)
      : file_(std::move(file)),
        config_(config),
        untrained_(untrained),
        provenance_(std::move(provenance)),
        tensors_(std::move(tensors)) {}

  const BundleConfig& config() const override { return config_; }
  bool untrained() const override { return untrained_; }
  // Computed on first use (a full bundle takes ~1 s to hash), once, thread-safely. Reading the
  // file pages it in; each 16 MiB is released after it is hashed so that hashing does not
  // count in resident memory (tensors in use are read back from the page cache).
  const std::string& model_hash() const override {
    std::call_once(hash_once_, [this] {
      constexpr size_t kChunk = size_t{16} << 20;  // at most 16 MiB of it resident at once
      hash_ = Sha256HexChunked(file_.data(), file_.size(), kChunk,
                               [this](const void* p, size_t n) { ReleasePages(p, n); });
    });
    return hash_;
  }
  void ReleasePages(const void* data, size_t bytes) const override {
    const uintptr_t page = static_cast<uintptr_t>(sysconf(_SC_PAGESIZE));
    const uintptr_t begin = (reinterpret_cast<uintptr_t>(data) + page - 1) / page * page;
    const uintptr_t end = (reinterpret_cast<uintptr_t>(data) + bytes) / page * page;
    const uintptr_t file_begin = reinterpret_cast<uintptr_t>(file_.data());
    if (end <= begin || begin < file_begin || end > file_begin + file_.size()) return;
    // Advisory: a read-only private file mapping reads dropped pages back from the file.
    madvise(reinterpret_cast<void*>(begin), end - begin, MADV_DONTNEED);
  }
  const std::string& path() const override { return file_.path(); }
  const std::string& provenance() const override { return provenance_; }
  bool Has(const std::string& name) const override { return tensors_.count(name) != 0; }

  StatusOr<ConstTensor> Tensor(const std::string& name,
                               std::initializer_list<int64_t> shape) const override {
    return Tensor(name, std::vector<int64_t>(shape));
  }
  StatusOr<ConstTensor> Tensor(const std::string& name,
                               const std::vector<int64_t>& shape) const override {
    const auto it = tensors_.find(name);
    if (it == tensors_.end()) {
      return NotFoundError(file_.path() + ": no tensor '" + name + "' in the bundle");
    }
    if (it->second.shape != shape) {
      return InvalidArgumentError(file_.path() + ": tensor '" + name + "' has shape " +
                                  ShapeToString(it->second.shape) + ", expected " +
                                  ShapeToString(shape));
    }
    return it->second;
  }
  std::vector<std::string> TensorNames() const override {
    std::vector<std::string> names;
    names.reserve(tensors_.size());
    for (const auto& [name, t] : tensors_) names.push_back(name);
    return names;
  }

 private:
  MappedFile file_;
  BundleConfig config_;
  bool untrained_;
  std::string provenance_;
  mutable std::once_flag hash_once_;
  mutable std::string hash_;
  std::map<std::string, ConstTensor> tensors_;
};

StatusOr<std::string> RequiredMetadata(const SafetensorsHeader& header, const std::string& key,
                                       const std::string& path) {
  const auto it = header.metadata.find(key);
  if (it == header.metadata.end()) {
    return InvalidArgumentError(path + ": not a lodge bundle (no __metadata__ '" + key + "')");
  }
  return it->second;
}

}  // namespace

StatusOr<std::shared_ptr<const Bundle>> Bundle::Open(const std::string& path) {
  LODGE_ASSIGN_OR_RETURN(MappedFile file, MappedFile::Open(path));
  LODGE_ASSIGN_OR_RETURN(SafetensorsHeader header,
                         ParseSafetensorsHeader(file.data(), file.size(), path));
  LODGE_ASSIGN_OR_RETURN(std::string format, RequiredMetadata(header, kMetaFormat, path));
  if (format != kFormatName) {
    return InvalidArgumentError(path + ": __metadata__ format is '" + format + "', expected '" +
                                kFormatName + "'");
  }
  LODGE_ASSIGN_OR_RETURN(std::string version, RequiredMetadata(header, kMetaFormatVersion, path));
  if (version != kFormatVersion) {
    return FailedPreconditionError(path + ": bundle format_version " + version +
                                   " is not supported (this build reads " + kFormatVersion +
                                   "); re-run lodge convert");
  }
  LODGE_ASSIGN_OR_RETURN(std::string config_text, RequiredMetadata(header, kMetaConfig, path));
  StatusOr<BundleConfig> config = ConfigFromJson(config_text);
  if (!config.ok()) return config.status().WithContext(path);
  LODGE_ASSIGN_OR_RETURN(std::string untrained_text,
                         RequiredMetadata(header, kMetaUntrained, path));
  if (untrained_text != "true" && untrained_text != "false") {
    return InvalidArgumentError(path + ": __metadata__ untrained is '" + untrained_text +
                                "', expected true or false");
  }
  const auto prov = header.metadata.find(kMetaProvenance);
  std::string provenance = prov == header.metadata.end() ? "" : prov->second;

  // Names, shapes and dtypes against the table the config implies.
  std::map<std::string, const SafetensorsEntry*> present;
  for (const SafetensorsEntry& e : header.tensors) present[e.name] = &e;
  std::map<std::string, std::vector<int64_t>> expected;
  for (const TensorSpec& s : RequiredBundleTensors(*config)) expected[s.name] = s.shape;
  std::map<std::string, std::vector<int64_t>> optional;
  for (const TensorSpec& s : OptionalBundleTensors()) optional[s.name] = s.shape;

  std::map<std::string, ConstTensor> tensors;
  for (const auto& [name, entry] : present) {
    auto it = expected.find(name);
    if (it == expected.end()) {
      it = optional.find(name);
      if (it == optional.end()) {
        return InvalidArgumentError(path + ": unexpected tensor '" + name +
                                    "' (not part of a bundle with this config)");
      }
    }
    if (entry->dtype != "F32") {
      return InvalidArgumentError(path + ": tensor '" + name + "' has dtype " + entry->dtype +
                                  ", expected F32");
    }
    if (entry->shape != it->second) {
      return InvalidArgumentError(path + ": tensor '" + name + "' has shape " +
                                  ShapeToString(entry->shape) + ", expected " +
                                  ShapeToString(it->second));
    }
    const uint8_t* p = file.data() + entry->begin;
    if (reinterpret_cast<uintptr_t>(p) % alignof(float) != 0) {
      return DataLossError(path + ": tensor '" + name + "' is not 4-byte aligned in the file");
    }
    tensors[name] = ConstTensor{name, entry->shape, reinterpret_cast<const float*>(p)};
  }

  for (const auto& [name, shape] : expected) {
    if (!present.count(name)) {
      return InvalidArgumentError(path + ": missing tensor '" + name + "' " + ShapeToString(shape) +
                                  " (" + std::to_string(expected.size()) +
                                  " required by the bundle config)");
    }
  }
  const bool untrained = untrained_text == "true";
  auto bundle = std::make_shared<const MappedBundle>(std::move(file), *config, untrained,
                                                     std::move(provenance), std::move(tensors));
  if (untrained) {
    GetLogger("model")->warn(
        "{}: this bundle holds RANDOM, UNTRAINED weights (lodge convert --random): its output "
        "is not a dance",
        path);
  }
  return std::shared_ptr<const Bundle>(std::move(bundle));
}

}  // namespace lodge::bundle
