#include "tests/nn/tiny_bundle.h"

#include <cstdlib>

#include "common/bundle/config.h"
#include "common/bundle/convert.h"
#include "tests/nn/memory_bundle.h"
#include "tests/util/test_util.h"

namespace lodge::nn_testing {

StatusOr<std::shared_ptr<const bundle::Bundle>> TinyBundle() {
  bundle::ConvertOptions options;
  options.global_checkpoint = lodge::testing::TestDataPath("golden/tiny_global/epoch=2999.ckpt");
  options.local_checkpoint = lodge::testing::TestDataPath("golden/tiny_local/epoch=299.ckpt");
  options.normalizer = lodge::testing::TestDataPath("golden/normalizer/Normalizer.pth");
  const std::string path = lodge::testing::ScratchDir() + "/tiny.safetensors";
  StatusOr<bundle::ConvertReport> report = bundle::ConvertCheckpoints(options, path);
  if (report.ok()) return bundle::Bundle::Open(path);
  // Development fallback until the converter exists: tensors exported to .npy files.
  const char* dir = std::getenv("LODGE_NN_DEV_WEIGHTS");
  if (report.status().code() != StatusCode::kUnimplemented || dir == nullptr) {
    return report.status();
  }
  auto b = std::make_shared<MemoryBundle>(bundle::PresetConfig(bundle::Preset::kTiny));
  LODGE_RETURN_IF_ERROR(b->AddNpyDir(std::string(dir) + "/tiny_global"));
  LODGE_RETURN_IF_ERROR(b->AddNpyDir(std::string(dir) + "/tiny_local"));
  return std::shared_ptr<const bundle::Bundle>(b);
}

}  // namespace lodge::nn_testing
