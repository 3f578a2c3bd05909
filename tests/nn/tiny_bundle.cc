#include "tests/nn/tiny_bundle.h"

#include "common/convert/convert.h"
#include "tests/util/test_util.h"

namespace lodge::nn_testing {

StatusOr<std::shared_ptr<const bundle::Bundle>> TinyBundle() {
  bundle::ConvertOptions options;
  options.global_checkpoint = lodge::testing::TestDataPath("golden/tiny_global/epoch=2999.ckpt");
  options.local_checkpoint = lodge::testing::TestDataPath("golden/tiny_local/epoch=299.ckpt");
  options.normalizer = lodge::testing::TestDataPath("golden/normalizer/Normalizer.pth");
  const std::string path = lodge::testing::ScratchDir() + "/tiny.safetensors";
  LODGE_ASSIGN_OR_RETURN(bundle::ConvertReport report, bundle::ConvertCheckpoints(options, path));
  (void)report;
  return bundle::Bundle::Open(path);
}

}  // namespace lodge::nn_testing
