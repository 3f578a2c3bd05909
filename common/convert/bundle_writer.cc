#include "common/convert/bundle_writer.h"

#include <cmath>

#include "common/bundle/config.h"
#include "common/bundle/format.h"
#include "common/bundle/safetensors.h"
#include "common/bundle/tensor_names.h"

namespace lodge::bundle {

Status WriteBundle(const std::string& path, const BundleContents& contents) {
  LODGE_RETURN_IF_ERROR(ValidateConfig(contents.config));
  std::vector<TensorSpec> specs = RequiredBundleTensors(contents.config);
  for (TensorSpec& s : OptionalBundleTensors()) {
    if (contents.tensors.count(s.name)) specs.push_back(std::move(s));
  }
  if (specs.size() != contents.tensors.size()) {
    for (const auto& [name, values] : contents.tensors) {
      bool known = false;
      for (const TensorSpec& s : specs) known = known || s.name == name;
      if (!known) {
        return InvalidArgumentError("bundle writer: unexpected tensor '" + name + "' for " + path);
      }
    }
  }
  std::vector<Float32Tensor> tensors;
  tensors.reserve(specs.size());
  for (const TensorSpec& s : specs) {
    const auto it = contents.tensors.find(s.name);
    if (it == contents.tensors.end()) {
      return InvalidArgumentError("bundle writer: missing tensor '" + s.name + "' " +
                                  ShapeToString(s.shape) + " for " + path);
    }
    int64_t numel = 1;
    for (int64_t d : s.shape) numel *= d;
    if (static_cast<int64_t>(it->second.size()) != numel) {
      return InvalidArgumentError("bundle writer: tensor '" + s.name + "' has " +
                                  std::to_string(it->second.size()) + " values, expected " +
                                  ShapeToString(s.shape));
    }
    for (size_t i = 0; i < it->second.size(); ++i) {
      if (!std::isfinite(it->second[i])) {
        return InvalidArgumentError("bundle writer: tensor '" + s.name +
                                    "' holds a non-finite "
                                    "value at flat index " +
                                    std::to_string(i));
      }
    }
    tensors.push_back(Float32Tensor{s.name, s.shape, it->second.data()});
  }
  const std::map<std::string, std::string> metadata = {
      {kMetaFormat, kFormatName},
      {kMetaFormatVersion, kFormatVersion},
      {kMetaConfig, ConfigToJson(contents.config)},
      {kMetaProvenance, contents.provenance_json},
      {kMetaUntrained, contents.untrained ? "true" : "false"}};
  return WriteSafetensors(path, tensors, metadata);
}

}  // namespace lodge::bundle
