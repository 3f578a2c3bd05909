#include "tests/nn/tiny_bundle.h"

#include <cstdlib>

#include "tests/nn/memory_bundle.h"

namespace lodge::nn_testing {

// TEMPORARY (development until branch `bundle` lands): tensors exported to .npy files.
StatusOr<std::shared_ptr<const bundle::Bundle>> TinyBundle() {
  const char* dir = std::getenv("LODGE_NN_DEV_WEIGHTS");
  if (dir == nullptr) return NotFoundError("LODGE_NN_DEV_WEIGHTS not set");
  auto b = std::make_shared<MemoryBundle>(TinyConfig());
  LODGE_RETURN_IF_ERROR(b->AddNpyDir(std::string(dir) + "/tiny_global"));
  LODGE_RETURN_IF_ERROR(b->AddNpyDir(std::string(dir) + "/tiny_local"));
  return std::shared_ptr<const bundle::Bundle>(b);
}

}  // namespace lodge::nn_testing
