// Bundle::Open, the writer and random bundles: round trip, config, metadata, and rejection of
// every malformed bundle with an error naming the tensor (or field).
#include "common/bundle/bundle.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/base/file_util.h"
#include "common/base/sha256.h"
#include "common/bundle/config.h"
#include "common/bundle/safetensors.h"
#include "common/bundle/schedule_buffers.h"
#include "common/bundle/tensor_names.h"
#include "common/convert/random_bundle.h"
#include "tests/bundle/bundle_test_util.h"
#include "tests/util/test_util.h"

namespace lodge::bundle {
namespace {

using nlohmann::json;

std::string WriteTiny(const std::string& dir, uint64_t seed = 7) {
  const std::string path = dir + "/tiny.safetensors";
  const Status s = WriteRandomBundle(path, PresetConfig(Preset::kTiny), seed);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return path;
}

// Opens `path`, expects failure whose message contains every needle.
void ExpectRejected(const std::string& path, const std::vector<std::string>& needles) {
  auto b = Bundle::Open(path);
  ASSERT_FALSE(b.ok()) << "bundle " << path << " was accepted";
  for (const auto& n : needles) {
    EXPECT_NE(b.status().message().find(n), std::string::npos)
        << "message '" << b.status().ToString() << "' does not mention '" << n << "'";
  }
}

TEST(Bundle, RandomTinyRoundTrip) {
  const std::string dir = lodge::testing::ScratchDir();
  const std::string path = WriteTiny(dir);
  auto opened = Bundle::Open(path);
  ASSERT_TRUE(opened.ok()) << opened.status().ToString();
  const Bundle& b = **opened;
  EXPECT_TRUE(b.untrained());
  EXPECT_EQ(b.path(), path);
  EXPECT_EQ(b.config().global.latent_dim, 64);
  EXPECT_EQ(b.config().local.num_layers, 9);
  EXPECT_EQ(b.config().local.seq_len, 256);
  EXPECT_EQ(b.TensorNames().size(), 249u + 350u + 26u + 5u);
  auto hash = Sha256HexOfFile(path);
  ASSERT_TRUE(hash.ok());
  EXPECT_EQ(b.model_hash(), *hash);
  EXPECT_EQ(json::parse(b.provenance())["random"], true);

  // Values: what MakeRandomBundle produced, and sensible statistics.
  const BundleContents contents = MakeRandomBundle(PresetConfig(Preset::kTiny), 7);
  for (const auto& [name, values] : contents.tensors) {
    ASSERT_TRUE(b.Has(name)) << name;
    std::vector<int64_t> shape;
    for (const auto& s : RequiredBundleTensors(b.config()))
      if (s.name == name) shape = s.shape;
    auto t = b.Tensor(name, shape);
    ASSERT_TRUE(t.ok()) << t.status().ToString();
    ASSERT_EQ(t->num_elements(), static_cast<int64_t>(values.size()));
    for (size_t i = 0; i < values.size(); ++i) ASSERT_EQ(t->data[i], values[i]) << name << i;
  }
  auto w = b.Tensor("global.input_projection.weight", {64, 139});
  ASSERT_TRUE(w.ok());
  double sum2 = 0;
  for (int64_t i = 0; i < w->num_elements(); ++i) sum2 += double(w->data[i]) * w->data[i];
  EXPECT_NEAR(std::sqrt(sum2 / w->num_elements()), kRandomWeightStd, 0.002);
  auto out = b.Tensor("local.refine_final_layer1.weight", {139, 64});
  ASSERT_TRUE(out.ok());
  sum2 = 0;
  for (int64_t i = 0; i < out->num_elements(); ++i) sum2 += double(out->data[i]) * out->data[i];
  EXPECT_NEAR(std::sqrt(sum2 / out->num_elements()), 0.1 * kRandomWeightStd, 0.0003);
  auto ln = b.Tensor("local.seqTransDecoder.stack.8.norm3.weight", {64});
  ASSERT_TRUE(ln.ok());
  EXPECT_EQ(ln->data[0], 1.0f);
  auto scale = b.Tensor("normalizer.scale_", {139});
  ASSERT_TRUE(scale.ok());
  EXPECT_EQ(scale->data[138], 1.0f);
  EXPECT_FALSE(b.Has(kSkeletonTensorName));
}

TEST(Bundle, SeedsGiveDifferentWeightsAndSameSeedSameFile) {
  const std::string dir = lodge::testing::ScratchDir();
  ASSERT_TRUE(WriteRandomBundle(dir + "/a", PresetConfig(Preset::kTiny), 1).ok());
  ASSERT_TRUE(WriteRandomBundle(dir + "/b", PresetConfig(Preset::kTiny), 1).ok());
  ASSERT_TRUE(WriteRandomBundle(dir + "/c", PresetConfig(Preset::kTiny), 2).ok());
  EXPECT_EQ(*Sha256HexOfFile(dir + "/a"), *Sha256HexOfFile(dir + "/b"));
  EXPECT_NE(*Sha256HexOfFile(dir + "/a"), *Sha256HexOfFile(dir + "/c"));
}

TEST(Bundle, TensorLookupErrorsNameTheTensorAndShapes) {
  auto b = Bundle::Open(WriteTiny(lodge::testing::ScratchDir()));
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  auto missing = (*b)->Tensor("global.no_such", {1});
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("global.no_such"), std::string::npos);
  auto wrong = (*b)->Tensor("global.final_layer.weight", {139, 65});
  EXPECT_EQ(wrong.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(wrong.status().message().find("(139, 64)"), std::string::npos);
  EXPECT_NE(wrong.status().message().find("(139, 65)"), std::string::npos);
}

// The schedule of random bundles must be the official one: compare with the buffers stored in
// the golden checkpoints, bit for bit (sha256 of the raw float32 bytes), except
// log_one_minus_alphas_cumprod: torch evaluates log with SLEEF's vectorised 1-ulp logf, we with
// the correctly rounded libm logf, so 7 of the 1000 values differ by one ulp there. (Converted
// bundles copy the checkpoint's buffers, so this only concerns --random bundles.)
TEST(Bundle, CosineScheduleEqualsGoldenCheckpointBuffers) {
  const auto buffers = CosineScheduleBuffers();
  ASSERT_EQ(buffers.size(), 13u);
  int checked = 0;
  for (const auto& g : testing::LoadTensorsJson("golden/tiny_global/tensors.json")) {
    if (g.key.rfind("diffusion.", 0) != 0 || g.key.find('.', 10) != std::string::npos) continue;
    const auto& v = buffers.at(g.key.substr(10));
    ASSERT_EQ(v.size(), 1000u);
    double sum = 0;
    for (float x : v) sum += x;
    if (g.key == "diffusion.log_one_minus_alphas_cumprod") {
      EXPECT_NEAR(sum, g.sum, 1e-5) << g.key;
    } else {
      EXPECT_EQ(Sha256Hex(v.data(), v.size() * 4), g.sha256) << g.key;
      EXPECT_NEAR(sum, g.sum, 1e-9 * std::max(1.0, std::abs(g.sum))) << g.key;
    }
    ++checked;
  }
  EXPECT_EQ(checked, 13);
  // spec §2.5 table.
  EXPECT_FLOAT_EQ(buffers.at("betas")[999], 0.999f);
  EXPECT_NEAR(buffers.at("alphas_cumprod")[499], 0.493843466, 1e-8);
  EXPECT_NEAR(buffers.at("sqrt_recip_alphas_cumprod")[19], 1.00087488, 1e-7);
}

class BundleRejects : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = lodge::testing::ScratchDir();
    good_ = WriteTiny(dir_);
  }
  std::string Edited(const std::function<void(json&)>& edit, size_t truncate = 0) {
    const std::string out = dir_ + "/edited.safetensors";
    testing::RewriteSafetensors(good_, out, edit, truncate);
    return out;
  }
  std::string dir_, good_;
};

TEST_F(BundleRejects, MissingTensor) {
  ExpectRejected(Edited([](json& h) { h.erase("local.mapping.unshared.7.2.bias"); }),
                 {"missing tensor", "local.mapping.unshared.7.2.bias"});
}

TEST_F(BundleRejects, UnexpectedTensor) {
  ExpectRejected(Edited([](json& h) {
                   h["global.diffusion.master_model.final_layer.bias"] =
                       h["global.final_layer.bias"];
                   h.erase("global.final_layer.bias");
                 }),
                 {"global.diffusion.master_model.final_layer.bias"});
}

TEST_F(BundleRejects, MisShapedTensor) {
  ExpectRejected(Edited([](json& h) {
                   h["global.final_layer.weight"]["shape"] = {64, 139};
                 }),
                 {"global.final_layer.weight", "(64, 139)", "(139, 64)"});
}

TEST_F(BundleRejects, WrongDtype) {
  // Same byte count (I32), so only the dtype check can catch it.
  ExpectRejected(Edited([](json& h) { h["normalizer.min_"]["dtype"] = "I32"; }),
                 {"normalizer.min_", "I32"});
}

TEST_F(BundleRejects, OutOfRangeTensor) {
  ExpectRejected(Edited([](json& h) {
                   auto& e = h["local.final_layer.bias"]["data_offsets"];
                   const uint64_t b = e[0];
                   e = {b + (uint64_t{1} << 40), b + (uint64_t{1} << 40) + 139 * 4};
                 }),
                 {"local.final_layer.bias", "outside"});
}

TEST_F(BundleRejects, HugeOffsetsDoNotOverflow) {
  ExpectRejected(Edited([](json& h) {
                   h["local.final_layer.bias"]["data_offsets"] = {UINT64_MAX - 3, UINT64_MAX};
                 }),
                 {"local.final_layer.bias"});
  ExpectRejected(Edited([](json& h) {
                   h["local.final_layer.bias"]["shape"] = {uint64_t{1} << 40, uint64_t{1} << 40};
                 }),
                 {"local.final_layer.bias"});
}

TEST_F(BundleRejects, OverlappingTensors) {
  ExpectRejected(Edited([](json& h) {
                   h["global.final_layer.bias"]["data_offsets"][0] =
                       h["global.final_layer.weight"]["data_offsets"][0];
                   h["global.final_layer.bias"]["data_offsets"][1] =
                       h["global.final_layer.weight"]["data_offsets"][0].get<uint64_t>() + 139 * 4;
                 }),
                 {"overlaps"});
}

TEST_F(BundleRejects, TruncatedFile) {
  auto bytes = ReadFileBytes(good_);
  ASSERT_TRUE(bytes.ok());
  const std::string path = dir_ + "/truncated.safetensors";
  ASSERT_TRUE(WriteFileAtomically(path, bytes->data(), bytes->size() - 100).ok());
  auto b = Bundle::Open(path);
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(b.status().message().find("truncated"), std::string::npos) << b.status().ToString();
  ASSERT_TRUE(WriteFileAtomically(path, bytes->data(), 5000).ok());  // header cut
  ExpectRejected(path, {path});
  ASSERT_TRUE(WriteFileAtomically(path, bytes->data(), 3).ok());
  ExpectRejected(path, {path});
}

TEST_F(BundleRejects, NotJsonHeader) {
  auto bytes = ReadFileBytes(good_);
  ASSERT_TRUE(bytes.ok());
  (*bytes)[8] = 'x';
  const std::string path = dir_ + "/garbage.safetensors";
  ASSERT_TRUE(WriteFileAtomically(path, bytes->data(), bytes->size()).ok());
  ExpectRejected(path, {path, "JSON"});
}

TEST_F(BundleRejects, MetadataProblems) {
  ExpectRejected(Edited([](json& h) { h["__metadata__"]["format"] = "other"; }), {"format"});
  ExpectRejected(Edited([](json& h) { h["__metadata__"]["format_version"] = "2"; }),
                 {"format_version"});
  ExpectRejected(Edited([](json& h) { h["__metadata__"].erase("config"); }), {"config"});
  ExpectRejected(Edited([](json& h) { h["__metadata__"]["untrained"] = "maybe"; }), {"untrained"});
  ExpectRejected(Edited([](json& h) {
                   json c = json::parse(h["__metadata__"]["config"].get<std::string>());
                   c["global"]["num_heads"] = 5;  // 64 % 5 != 0
                   h["__metadata__"]["config"] = c.dump();
                 }),
                 {"num_heads"});
  ExpectRejected(Edited([](json& h) {
                   json c = json::parse(h["__metadata__"]["config"].get<std::string>());
                   c["local"]["num_layers"] = 8;  // the file has 9 decoder layers
                   h["__metadata__"]["config"] = c.dump();
                 }),
                 {"local.seqTransDecoder.stack.8"});
}

TEST(Bundle, OpenMissingFileIsNotFound) {
  auto b = Bundle::Open("/nonexistent/model.safetensors");
  EXPECT_EQ(b.status().code(), StatusCode::kNotFound);
  EXPECT_NE(b.status().message().find("/nonexistent/model.safetensors"), std::string::npos);
}

TEST(Bundle, SkeletonIsOptionalButChecked) {
  const std::string dir = lodge::testing::ScratchDir();
  BundleContents c = MakeRandomBundle(PresetConfig(Preset::kTiny), 3);
  c.tensors[kSkeletonTensorName] = std::vector<float>(55 * 3, 0.5f);
  ASSERT_TRUE(WriteBundle(dir + "/s.safetensors", c).ok());
  auto b = Bundle::Open(dir + "/s.safetensors");
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  EXPECT_TRUE((*b)->Has(kSkeletonTensorName));
  auto j = (*b)->Tensor(kSkeletonTensorName, {55, 3});
  ASSERT_TRUE(j.ok());
  EXPECT_EQ(j->data[164], 0.5f);
  c.tensors[kSkeletonTensorName].resize(22 * 3);
  const Status s = WriteBundle(dir + "/bad.safetensors", c);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find(kSkeletonTensorName), std::string::npos);
}

TEST(Bundle, WriterRefusesNonFiniteAndUnknownTensors) {
  const std::string dir = lodge::testing::ScratchDir();
  BundleContents c = MakeRandomBundle(PresetConfig(Preset::kTiny), 3);
  c.tensors["global.final_layer.bias"][5] = NAN;
  Status s = WriteBundle(dir + "/x", c);
  EXPECT_NE(s.message().find("global.final_layer.bias"), std::string::npos) << s.ToString();
  c = MakeRandomBundle(PresetConfig(Preset::kTiny), 3);
  c.tensors["global.extra"] = {1.0f};
  s = WriteBundle(dir + "/x", c);
  EXPECT_NE(s.message().find("global.extra"), std::string::npos) << s.ToString();
}

}  // namespace
}  // namespace lodge::bundle
