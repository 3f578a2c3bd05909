// The torch archive reader on the golden tiny checkpoints: the Lightning structure as the
// golden README describes it (OrderedDict state_dict with its `_metadata` BUILD state, storages
// at cuda:0, 0-d tensors incl. inf in the ModelCheckpoint callback state, shared storages
// between DanceDecoder.* and diffusion.model.* and among the rotary.freqs buffers).
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "common/convert/torch_file.h"
#include "tests/util/test_util.h"

namespace lodge::bundle {
namespace {

using pickle::Kind;

std::unique_ptr<TorchFile> OpenGlobal() {
  auto f = TorchFile::Open(lodge::testing::TestDataPath("golden/tiny_global/epoch=2999.ckpt"));
  EXPECT_TRUE(f.ok()) << f.status().ToString();
  return f.ok() ? std::move(*f) : nullptr;
}

TEST(TorchFileGolden, LightningStructure) {
  auto f = OpenGlobal();
  ASSERT_TRUE(f);
  EXPECT_EQ(f->stem(), "epoch=2999");
  const pickle::Value& root = f->root();
  ASSERT_EQ(root.kind, Kind::kDict);
  EXPECT_EQ(root.Find("epoch")->int_value, 2999);
  EXPECT_TRUE(root.Find("pytorch-lightning_version")->is_str("1.9.5"));
  const pickle::Value* sd = root.Find("state_dict");
  ASSERT_TRUE(sd && sd->kind == Kind::kDict);
  EXPECT_EQ(sd->entries.size(), 760u);
  ASSERT_NE(sd->Attribute("_metadata"), nullptr);  // OrderedDict BUILD state
  for (const auto& [k, v] : sd->entries) {
    ASSERT_EQ(v->kind, Kind::kTensor) << k->text;
    EXPECT_EQ(v->tensor.storage->location, "cuda:0") << k->text;
    EXPECT_EQ(v->tensor.storage->type, "FloatStorage") << k->text;
  }
  ASSERT_NE(root.Find("optimizer_states"), nullptr);
  EXPECT_EQ(root.Find("optimizer_states")->kind, Kind::kList);
}

TEST(TorchFileGolden, ZeroDimTensorsInTheCallbackStateIncludingInf) {
  auto f = OpenGlobal();
  ASSERT_TRUE(f);
  const pickle::Value* callbacks = f->root().Find("callbacks");
  ASSERT_TRUE(callbacks && callbacks->kind == Kind::kDict);
  int zero_dim = 0, inf = 0;
  for (const auto& [name, state] : callbacks->entries) {
    for (const auto& [k, v] : state->entries) {
      if (v->kind != Kind::kTensor || !v->tensor.size.empty()) continue;
      auto x = f->ReadFloat32(v->tensor, k->text);
      ASSERT_TRUE(x.ok()) << x.status().ToString();
      ASSERT_EQ(x->size(), 1u);
      EXPECT_FALSE(std::isnan((*x)[0])) << k->text;
      ++zero_dim;
      inf += std::isinf((*x)[0]) ? 1 : 0;
    }
  }
  EXPECT_GE(zero_dim, 2);
  EXPECT_GE(inf, 1);
}

TEST(TorchFileGolden, SharedStoragesComeOutRight) {
  auto f = OpenGlobal();
  ASSERT_TRUE(f);
  const pickle::Value* sd = f->root().Find("state_dict");
  ASSERT_TRUE(sd);
  auto tensor = [&](const std::string& key) { return &sd->Find(key)->tensor; };
  const std::string w = "final_layer.weight";
  EXPECT_EQ(tensor("DanceDecoder." + w)->storage->key,
            tensor("diffusion.model." + w)->storage->key);
  EXPECT_NE(tensor("DanceDecoder." + w)->storage->key,
            tensor("diffusion.master_model." + w)->storage->key);
  auto a = f->ReadFloat32(*tensor("DanceDecoder." + w), w);
  auto b = f->ReadFloat32(*tensor("diffusion.model." + w), w);
  auto m = f->ReadFloat32(*tensor("diffusion.master_model." + w), w);
  ASSERT_TRUE(a.ok() && b.ok() && m.ok());
  EXPECT_EQ(*a, *b);
  EXPECT_NE(*a, *m);  // the EMA copy is the untouched init
  std::set<std::string> rotary_keys;
  std::vector<float> first;
  for (const auto& [k, v] : sd->entries) {
    if (k->text.rfind("DanceDecoder.", 0) != 0 || k->text.find("rotary.freqs") == std::string::npos)
      continue;
    rotary_keys.insert(v->tensor.storage->key);
    auto x = f->ReadFloat32(v->tensor, k->text);
    ASSERT_TRUE(x.ok());
    if (first.empty()) first = *x;
    EXPECT_EQ(*x, first) << k->text;
  }
  EXPECT_EQ(rotary_keys.size(), 1u);  // one RotaryEmbedding shared by every layer
  ASSERT_EQ(first.size(), 32u);
  EXPECT_EQ(first[0], 1.0f);
}

}  // namespace
}  // namespace lodge::bundle
