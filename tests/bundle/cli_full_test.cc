// `lodge convert --random --preset full` through the binary: exactly the keys and shapes of
// keys_global.json / keys_local.json. Writes ~430 MB (4-16 s here, disk bound): label `heavy`.
// The default suite covers the same table with TensorNames.* (fast, no 430 MB write).
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "common/base/file_util.h"
#include "common/bundle/bundle.h"
#include "common/bundle/tensor_names.h"
#include "tests/bundle/bundle_test_util.h"
#include "tests/util/test_util.h"

namespace lodge::bundle {
namespace {

using ::lodge::testing::CommandResult;
std::string Q(const std::string& s) { return ::lodge::testing::ShellQuote(s); }

CommandResult RunLodge(const std::string& args) {
  return ::lodge::testing::RunCommand(LODGE_CLI_PATH, args);
}

// The full-size random bundle has exactly the released networks' tensors (keys_*.json), plus
// the schedules and the normalizer.
TEST(ConvertCliFull, RandomFullHasExactlyTheReleasedKeysAndShapes) {
  const std::string out = lodge::testing::ScratchDir() + "/full.safetensors";
  const CommandResult r = RunLodge("convert --random --preset full -o " + Q(out));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  {
    auto opened = Bundle::Open(out);
    ASSERT_TRUE(opened.ok()) << opened.status().ToString();
    const Bundle& b = **opened;
    size_t expected = 0;
    for (const auto& [file, prefix] :
         {std::pair{"golden/keys_global.json", "global."}, {"golden/keys_local.json", "local."}}) {
      for (const auto& k : testing::LoadKeysJson(file)) {
        auto t = b.Tensor(prefix + k.key, k.shape);
        EXPECT_TRUE(t.ok()) << t.status().ToString();
        ++expected;
      }
      const nlohmann::json j = testing::LoadJson(file);
      for (const auto& e : j["lightning_state_dict"]["keys"]) {
        const std::string key = e[0];
        if (key.rfind("diffusion.", 0) == 0 && key.find('.', 10) == std::string::npos) {
          EXPECT_TRUE(b.Tensor(prefix + key, e[1].get<std::vector<int64_t>>()).ok()) << key;
          ++expected;
        }
      }
    }
    EXPECT_EQ(expected, 249u + 350u + 26u);
    EXPECT_EQ(b.TensorNames().size(), expected + NormalizerFieldNames().size());
    EXPECT_EQ(b.config().global.latent_dim, 512);
    EXPECT_EQ(b.config().local.num_layers, 9);
  }
  std::filesystem::remove(out);  // 430 MB
}

}  // namespace
}  // namespace lodge::bundle
