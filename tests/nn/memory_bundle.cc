#include "tests/nn/memory_bundle.h"

#include "common/bundle/tensor_names.h"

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

StatusOr<bundle::ConstTensor> MemoryBundle::Tensor(const std::string& name,
                                                   const std::vector<int64_t>& shape) const {
  auto it = tensors_.find(name);
  if (it == tensors_.end()) return NotFoundError("bundle has no tensor " + name);
  if (it->second.shape != shape) {
    return InvalidArgumentError("bundle tensor " + name + " has shape " +
                                ShapeString(it->second.shape) + ", expected " + ShapeString(shape));
  }
  return bundle::ConstTensor{name, it->second.shape, it->second.values.data()};
}

std::vector<std::string> MemoryBundle::TensorNames() const {
  std::vector<std::string> names;
  for (const auto& [name, entry] : tensors_) names.push_back(name);
  return names;
}

StatusOr<std::shared_ptr<MemoryBundle>> MemoryBundleFromContents(
    const bundle::BundleContents& contents) {
  auto b = std::make_shared<MemoryBundle>(contents.config);
  for (const bundle::TensorSpec& spec : bundle::RequiredBundleTensors(contents.config)) {
    auto it = contents.tensors.find(spec.name);
    if (it == contents.tensors.end()) return NotFoundError("contents lack tensor " + spec.name);
    int64_t n = 1;
    for (int64_t d : spec.shape) n *= d;
    if (static_cast<int64_t>(it->second.size()) != n) {
      return InvalidArgumentError("contents tensor " + spec.name + " has " +
                                  std::to_string(it->second.size()) + " values, table shape " +
                                  bundle::ShapeToString(spec.shape));
    }
    b->Add(spec.name, spec.shape, it->second);
  }
  return b;
}

}  // namespace lodge::nn_testing
