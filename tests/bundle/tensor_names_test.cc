// The tensor-name table against the official key lists: the full preset must give exactly the
// 249 / 350 keys of keys_global.json / keys_local.json (same order and shapes), the tiny preset
// exactly the DanceDecoder.* keys of the golden tiny checkpoints.
#include "common/bundle/tensor_names.h"

#include <gtest/gtest.h>

#include "common/bundle/config.h"
#include "common/bundle/format.h"
#include "tests/bundle/bundle_test_util.h"
#include "tests/util/test_util.h"

namespace lodge::bundle {
namespace {

using testing::GoldenTensor;

void ExpectSameTable(const std::vector<TensorSpec>& actual,
                     const std::vector<GoldenTensor>& expected) {
  ASSERT_EQ(actual.size(), expected.size());
  for (size_t i = 0; i < actual.size(); ++i) {
    EXPECT_EQ(actual[i].name, expected[i].key) << "at index " << i;
    EXPECT_EQ(actual[i].shape, expected[i].shape) << expected[i].key;
    EXPECT_EQ(expected[i].dtype, "float32") << expected[i].key;
  }
}

std::vector<GoldenTensor> DanceDecoderEntries(const std::string& tensors_json) {
  std::vector<GoldenTensor> out;
  const std::string prefix = "DanceDecoder.";
  for (GoldenTensor& t : testing::LoadTensorsJson(tensors_json)) {
    if (t.key.rfind(prefix, 0) == 0) {
      t.key = t.key.substr(prefix.size());
      out.push_back(std::move(t));
    }
  }
  return out;
}

TEST(TensorNames, FullGlobalMatchesKeysGlobalJson) {
  const auto expected = testing::LoadKeysJson("golden/keys_global.json");
  ASSERT_EQ(expected.size(), 249u);
  ExpectSameTable(NetworkTensorSpecs(PresetConfig(Preset::kFull).global, NetworkKind::kGlobal),
                  expected);
}

TEST(TensorNames, FullLocalMatchesKeysLocalJson) {
  const auto expected = testing::LoadKeysJson("golden/keys_local.json");
  ASSERT_EQ(expected.size(), 350u);
  ExpectSameTable(NetworkTensorSpecs(PresetConfig(Preset::kFull).local, NetworkKind::kLocal),
                  expected);
}

TEST(TensorNames, FullParameterCountsMatchSpec) {
  // spec §2.4 / keys_*.json n_params: 47,459,979 (global) and 60,765,462 (local) parameters
  // (the rotary.freqs buffers are not parameters).
  auto count = [](const std::vector<TensorSpec>& specs) {
    int64_t n = 0;
    for (const auto& s : specs) {
      if (s.init == InitKind::kRotaryFreqs) continue;
      int64_t e = 1;
      for (int64_t d : s.shape) e *= d;
      n += e;
    }
    return n;
  };
  const BundleConfig c = PresetConfig(Preset::kFull);
  EXPECT_EQ(count(NetworkTensorSpecs(c.global, NetworkKind::kGlobal)), 47459979);
  EXPECT_EQ(count(NetworkTensorSpecs(c.local, NetworkKind::kLocal)), 60765462);
}

TEST(TensorNames, TinyMatchesGoldenTinyCheckpoints) {
  const BundleConfig c = PresetConfig(Preset::kTiny);
  ExpectSameTable(NetworkTensorSpecs(c.global, NetworkKind::kGlobal),
                  DanceDecoderEntries("golden/tiny_global/tensors.json"));
  ExpectSameTable(NetworkTensorSpecs(c.local, NetworkKind::kLocal),
                  DanceDecoderEntries("golden/tiny_local/tensors.json"));
}

TEST(TensorNames, ScheduleBuffersMatchTheCheckpointsBufferList) {
  std::vector<std::string> golden;
  const nlohmann::json keys = testing::LoadJson("golden/keys_global.json");
  for (const auto& e : keys["lightning_state_dict"]["keys"]) {
    const std::string key = e[0];
    if (key.rfind("diffusion.", 0) == 0 && key.find('.', 10) == std::string::npos) {
      golden.push_back(key.substr(10));
      EXPECT_EQ(e[1].get<std::vector<int64_t>>(), std::vector<int64_t>{kScheduleSteps});
    }
  }
  EXPECT_EQ(ScheduleBufferNames(), golden);
}

TEST(TensorNames, RequiredBundleTensorsAreNetworksSchedulesAndNormalizer) {
  const BundleConfig c = PresetConfig(Preset::kFull);
  const auto specs = RequiredBundleTensors(c);
  EXPECT_EQ(specs.size(), 249u + 350u + 2 * 13u + 5u);
  EXPECT_EQ(specs.front().name, "global.null_cond_embed");
  int normalizer = 0;
  for (const auto& s : specs) {
    if (s.name.rfind("normalizer.", 0) == 0) {
      ++normalizer;
      EXPECT_EQ(s.shape, std::vector<int64_t>{139});
    }
  }
  EXPECT_EQ(normalizer, 5);
  ASSERT_EQ(OptionalBundleTensors().size(), 1u);
  EXPECT_EQ(OptionalBundleTensors()[0].name, "skeleton.rest_joints");
  EXPECT_EQ(OptionalBundleTensors()[0].shape, (std::vector<int64_t>{55, 3}));
}

// The loader accepts a full-size bundle whose tensor list comes straight from keys_*.json (not
// from our table), and rejects it when one of those keys is dropped.
TEST(TensorNames, LoaderAcceptsTheFullSizeKeyLists) {
  std::vector<std::pair<std::string, std::vector<int64_t>>> tensors;
  for (const auto& [file, prefix] :
       {std::pair{"golden/keys_global.json", "global."}, {"golden/keys_local.json", "local."}}) {
    for (const auto& k : testing::LoadKeysJson(file)) tensors.emplace_back(prefix + k.key, k.shape);
    const nlohmann::json j = testing::LoadJson(file);
    for (const auto& e : j["lightning_state_dict"]["keys"]) {
      const std::string key = e[0];
      if (key.rfind("diffusion.", 0) == 0 && key.find('.', 10) == std::string::npos) {
        tensors.emplace_back(prefix + key, e[1].get<std::vector<int64_t>>());
      }
    }
  }
  for (const auto& f : NormalizerFieldNames())
    tensors.emplace_back("normalizer." + f, std::vector<int64_t>{139});
  ASSERT_EQ(tensors.size(), 249u + 350u + 26u + 5u);
  const std::map<std::string, std::string> metadata = {
      {kMetaFormat, kFormatName},
      {kMetaFormatVersion, kFormatVersion},
      {kMetaConfig, ConfigToJson(PresetConfig(Preset::kFull))},
      {kMetaProvenance, "{}"},
      {kMetaUntrained, "true"}};
  const std::string dir = lodge::testing::ScratchDir();
  testing::WriteSparseSafetensors(dir + "/full.safetensors", tensors, metadata);
  auto b = Bundle::Open(dir + "/full.safetensors");
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  EXPECT_EQ((*b)->TensorNames().size(), tensors.size());
  EXPECT_TRUE((*b)->Tensor("local.seqTransDecoder.stack.8.film3.block.1.weight", {1024, 512}).ok());
  EXPECT_TRUE((*b)->Tensor("global.null_cond_embed", {1, 1024, 512}).ok());

  tensors.erase(tensors.begin() + 100);
  testing::WriteSparseSafetensors(dir + "/short.safetensors", tensors, metadata);
  auto s = Bundle::Open(dir + "/short.safetensors");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("missing tensor"), std::string::npos)
      << s.status().ToString();
}

}  // namespace
}  // namespace lodge::bundle
