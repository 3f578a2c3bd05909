// `lodge convert` on the golden tiny checkpoints: the bundle's tensors must equal the source
// bit for bit (sha256 of the raw little-endian bytes and float64 sum from tiny_*/tensors.json,
// the normalizer fields against their .npy files), with the right config and provenance; and
// every kind of bad input (truncated, corrupted, not a checkpoint, wrong kind, a tensor
// missing, a wrong shape, a bad normalizer or skeleton) is a clear error naming the file and,
// where there is one, the tensor.
#include "common/convert/convert.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>

#include "common/base/file_util.h"
#include "common/base/npy.h"
#include "common/base/sha256.h"
#include "common/bundle/config.h"
#include "common/bundle/tensor_names.h"
#include "tests/bundle/bundle_test_util.h"
#include "tests/bundle/torch_test_writer.h"
#include "tests/util/test_util.h"

namespace lodge::bundle {
namespace {

using nlohmann::json;

std::string GlobalCkpt() {
  return lodge::testing::TestDataPath("golden/tiny_global/epoch=2999.ckpt");
}
std::string LocalCkpt() { return lodge::testing::TestDataPath("golden/tiny_local/epoch=299.ckpt"); }
std::string NormalizerPth() {
  return lodge::testing::TestDataPath("golden/normalizer/Normalizer.pth");
}

ConvertOptions GoldenOptions() { return {GlobalCkpt(), LocalCkpt(), NormalizerPth(), ""}; }

void ExpectError(const StatusOr<ConvertReport>& r, const std::vector<std::string>& needles) {
  ASSERT_FALSE(r.ok()) << "conversion unexpectedly succeeded";
  for (const auto& n : needles) {
    EXPECT_NE(r.status().message().find(n), std::string::npos)
        << "'" << r.status().ToString() << "' does not mention '" << n << "'";
  }
}

TEST(Convert, GoldenTinyCheckpointsBitForBit) {
  const std::string out = lodge::testing::ScratchDir() + "/tiny.safetensors";
  auto report = ConvertCheckpoints(GoldenOptions(), out);
  ASSERT_TRUE(report.ok()) << report.status().ToString();
  EXPECT_EQ(report->num_global, 249);
  EXPECT_EQ(report->num_local, 350);
  auto opened = Bundle::Open(out);
  ASSERT_TRUE(opened.ok()) << opened.status().ToString();
  const Bundle& b = **opened;
  EXPECT_FALSE(b.untrained());
  EXPECT_EQ(b.TensorNames().size(), 630u);

  // Config: exactly the tiny dims (heads from the checkpoints' hyper_parameters).
  const BundleConfig tiny = PresetConfig(Preset::kTiny);
  EXPECT_EQ(ConfigToJson(b.config()), ConfigToJson(tiny));

  int compared = 0, differs_from_ema = 0;
  for (const auto& [dir, prefix] :
       {std::pair{"tiny_global", "global."}, {"tiny_local", "local."}}) {
    const auto golden = testing::LoadTensorsJson(std::string("golden/") + dir + "/tensors.json");
    std::map<std::string, std::string> master_sha;
    for (const auto& g : golden) {
      if (g.key.rfind("diffusion.master_model.", 0) == 0) master_sha[g.key.substr(23)] = g.sha256;
    }
    for (const auto& g : golden) {
      std::string name;
      if (g.key.rfind("DanceDecoder.", 0) == 0) {
        name = prefix + g.key.substr(13);
      } else if (g.key.rfind("diffusion.", 0) == 0 && g.key.find('.', 10) == std::string::npos) {
        name = prefix + g.key;
      } else {
        continue;
      }
      auto t = b.Tensor(name, g.shape);
      ASSERT_TRUE(t.ok()) << t.status().ToString();
      EXPECT_EQ(Sha256Hex(t->data, t->num_elements() * sizeof(float)), g.sha256) << name;
      double sum = 0;
      for (int64_t i = 0; i < t->num_elements(); ++i) sum += t->data[i];
      EXPECT_NEAR(sum, g.sum, 1e-9 * std::max(1.0, std::abs(g.sum))) << name;
      ++compared;
      if (g.key.rfind("DanceDecoder.", 0) == 0 && master_sha.count(g.key.substr(13)) &&
          master_sha[g.key.substr(13)] != g.sha256) {
        ++differs_from_ema;
      }
    }
  }
  EXPECT_EQ(compared, 249 + 350 + 2 * 13);
  // The EMA copy differs in most tensors (it is the untouched init: 210 of 599 here), so a
  // converter reading it would fail above.
  EXPECT_GT(differs_from_ema, 200);

  for (const std::string& field : NormalizerFieldNames()) {
    const NpyArray expected = lodge::testing::LoadNpy("golden/normalizer/" + field + ".npy");
    auto t = b.Tensor("normalizer." + field, {139});
    ASSERT_TRUE(t.ok()) << t.status().ToString();
    ASSERT_EQ(expected.num_elements(), 139);
    EXPECT_EQ(std::memcmp(t->data, expected.data<float>(), 139 * 4), 0) << field;
  }
  EXPECT_FALSE(b.Has(kSkeletonTensorName));

  const json prov = json::parse(b.provenance());
  EXPECT_EQ(prov["converter"], kConverterVersion);
  EXPECT_EQ(prov["sources"]["global"]["file"], "epoch=2999.ckpt");
  EXPECT_EQ(prov["sources"]["global"]["sha256"], *Sha256HexOfFile(GlobalCkpt()));
  EXPECT_EQ(prov["sources"]["local"]["sha256"], *Sha256HexOfFile(LocalCkpt()));
  EXPECT_EQ(prov["sources"]["normalizer"]["sha256"], *Sha256HexOfFile(NormalizerPth()));
  EXPECT_EQ(prov["sources"]["global"]["num_heads_from"], "hyper_parameters");
  EXPECT_EQ(prov["date"].get<std::string>().size(), 20u);  // 2026-01-01T00:00:00Z
}

TEST(Convert, SkeletonIsCopiedAndChecked) {
  const std::string dir = lodge::testing::ScratchDir();
  std::vector<float> joints(55 * 3);
  for (size_t i = 0; i < joints.size(); ++i) joints[i] = 0.01f * static_cast<float>(i) - 0.3f;
  ASSERT_TRUE(WriteNpy(dir + "/J.npy", MakeNpyFloat32({55, 3}, joints.data())).ok());
  ConvertOptions o = GoldenOptions();
  o.skeleton = dir + "/J.npy";
  auto r = ConvertCheckpoints(o, dir + "/b.safetensors");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  auto b = Bundle::Open(dir + "/b.safetensors");
  ASSERT_TRUE(b.ok());
  auto t = (*b)->Tensor(kSkeletonTensorName, {55, 3});
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(std::memcmp(t->data, joints.data(), joints.size() * 4), 0);

  ASSERT_TRUE(WriteNpy(dir + "/J22.npy", MakeNpyFloat32({22, 3}, joints.data())).ok());
  o.skeleton = dir + "/J22.npy";
  ExpectError(ConvertCheckpoints(o, dir + "/c.safetensors"), {"J22.npy", "(22, 3)"});
  EXPECT_FALSE(std::filesystem::exists(dir + "/c.safetensors"));
}

TEST(Convert, NumHeadsFallsBackToTheYamlThenTheDefault) {
  const std::string dir = lodge::testing::ScratchDir();
  const std::string ckpt = dir + "/epoch=2999.ckpt";
  testing::EditedCopy(GlobalCkpt(), ckpt, [](std::string* pkl) {
    testing::ReplaceSameLength(pkl, "num_heads", "num_headz");  // hide it in hyper_parameters
  });
  ConvertOptions o = GoldenOptions();
  o.global_checkpoint = ckpt;
  // No yaml beside it: the released default 8 (64 % 8 == 0, so still a valid tiny model).
  auto r = ConvertCheckpoints(o, dir + "/a.safetensors");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->config.global.num_heads, kDefaultNumHeads);
  EXPECT_EQ(r->config.local.num_heads, 4);  // from the local checkpoint's hyper_parameters
  // The training yaml beside the checkpoint (as in the released layout) wins over the default.
  auto yaml = ReadFileString(lodge::testing::TestDataPath("golden/tiny_global/global_train.yaml"));
  ASSERT_TRUE(yaml.ok());
  ASSERT_TRUE(WriteFileAtomically(dir + "/global_train.yaml", *yaml).ok());
  r = ConvertCheckpoints(o, dir + "/b.safetensors");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->config.global.num_heads, 4);
  auto b = Bundle::Open(dir + "/b.safetensors");
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(json::parse((*b)->provenance())["sources"]["global"]["num_heads_from"],
            dir + "/global_train.yaml");
}

class ConvertRejects : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = lodge::testing::ScratchDir(); }
  std::string dir_;
};

TEST_F(ConvertRejects, TruncatedCheckpoint) {
  auto bytes = ReadFileBytes(GlobalCkpt());
  ASSERT_TRUE(bytes.ok());
  const std::string path = dir_ + "/truncated.ckpt";
  ASSERT_TRUE(WriteFileAtomically(path, bytes->data(), bytes->size() / 2).ok());
  ConvertOptions o = GoldenOptions();
  o.global_checkpoint = path;
  auto r = ConvertCheckpoints(o, dir_ + "/out.safetensors");
  ExpectError(r, {path, "truncated"});
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/out.safetensors"));
}

TEST_F(ConvertRejects, CorruptedBytes) {
  auto bytes = ReadFileBytes(LocalCkpt());
  ASSERT_TRUE(bytes.ok());
  // Inside data.pkl (the first record, 300 KB): the CRC check must catch it.
  for (size_t i = 2000; i < 2016; ++i) (*bytes)[i] ^= 0x5a;
  const std::string path = dir_ + "/corrupted.ckpt";
  ASSERT_TRUE(WriteFileAtomically(path, bytes->data(), bytes->size()).ok());
  ConvertOptions o = GoldenOptions();
  o.local_checkpoint = path;
  auto r = ConvertCheckpoints(o, dir_ + "/out.safetensors");
  ExpectError(r, {path, "corrupted"});
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
}

TEST_F(ConvertRejects, CorruptedTensorStorage) {
  // Flip bytes inside the storage of DanceDecoder.null_cond_embed (record data/0, 256 KB).
  auto records = testing::ReadZip(GlobalCkpt());
  testing::WriteZip(dir_ + "/g.ckpt", records);  // same content, our own layout
  auto bytes = ReadFileBytes(dir_ + "/g.ckpt");
  ASSERT_TRUE(bytes.ok());
  const std::string& storage = records.at("epoch=2999/data/0");
  const std::string probe = storage.substr(1000, 64);
  const std::string all(bytes->begin(), bytes->end());
  const size_t at = all.find(probe);
  ASSERT_NE(at, std::string::npos);
  (*bytes)[at + 10] ^= 0x01;
  ASSERT_TRUE(WriteFileAtomically(dir_ + "/g.ckpt", bytes->data(), bytes->size()).ok());
  ConvertOptions o = GoldenOptions();
  o.global_checkpoint = dir_ + "/g.ckpt";
  auto r = ConvertCheckpoints(o, dir_ + "/out.safetensors");
  ExpectError(r, {"g.ckpt", "data/0", "corrupted"});
}

TEST_F(ConvertRejects, ZipThatIsNotACheckpoint) {
  testing::WriteZip(dir_ + "/notes.zip", {{"notes/readme.txt", "not a checkpoint"}});
  ConvertOptions o = GoldenOptions();
  o.global_checkpoint = dir_ + "/notes.zip";
  ExpectError(ConvertCheckpoints(o, dir_ + "/out"), {"notes.zip", "data.pkl"});
  // A torch.save file that is not a Lightning checkpoint (the Normalizer).
  o.global_checkpoint = NormalizerPth();
  ExpectError(ConvertCheckpoints(o, dir_ + "/out"),
              {"Normalizer.pth", "not a Lightning checkpoint"});
  // A file that is not a zip at all (a bundle).
  auto bundle = ConvertCheckpoints(GoldenOptions(), dir_ + "/b.safetensors");
  ASSERT_TRUE(bundle.ok());
  o.global_checkpoint = dir_ + "/b.safetensors";
  ExpectError(ConvertCheckpoints(o, dir_ + "/out"), {"b.safetensors", "not a torch.save zip"});
}

TEST_F(ConvertRejects, WrongKind) {
  ConvertOptions o = GoldenOptions();
  std::swap(o.global_checkpoint, o.local_checkpoint);
  ExpectError(ConvertCheckpoints(o, dir_ + "/out"),
              {"epoch=299.ckpt", "local (Refine_DanceDecoder) checkpoint", "--global"});
  o = GoldenOptions();
  o.local_checkpoint = GlobalCkpt();
  ExpectError(ConvertCheckpoints(o, dir_ + "/out"), {"epoch=2999.ckpt", "--local"});
  o = GoldenOptions();
  o.normalizer = GlobalCkpt();
  ExpectError(ConvertCheckpoints(o, dir_ + "/out"), {"epoch=2999.ckpt", "not a LODGE Normalizer"});
}

TEST_F(ConvertRejects, MissingTensor) {
  testing::EditedCopy(LocalCkpt(), dir_ + "/epoch=299.ckpt", [](std::string* pkl) {
    testing::ReplaceSameLength(pkl, "DanceDecoder.mapping.unshared.3.2.bias",
                               "DanceDecoder.mapping.unshared.3.2.bia_");
  });
  ConvertOptions o = GoldenOptions();
  o.local_checkpoint = dir_ + "/epoch=299.ckpt";
  ExpectError(ConvertCheckpoints(o, dir_ + "/out"),
              {"epoch=299.ckpt", "lacks tensor 'DanceDecoder.mapping.unshared.3.2.bias'"});
}

TEST_F(ConvertRejects, MissingScheduleBuffer) {
  testing::EditedCopy(GlobalCkpt(), dir_ + "/epoch=2999.ckpt", [](std::string* pkl) {
    testing::ReplaceSameLength(pkl, "diffusion.posterior_mean_coef2",
                               "diffusion.posterior_mean_coefX");
  });
  ConvertOptions o = GoldenOptions();
  o.global_checkpoint = dir_ + "/epoch=2999.ckpt";
  ExpectError(ConvertCheckpoints(o, dir_ + "/out"), {"diffusion.posterior_mean_coef2"});
}

TEST_F(ConvertRejects, WrongShapes) {
  // Swap the names of two same-length keys with different shapes: (128,) and (64,).
  testing::EditedCopy(GlobalCkpt(), dir_ + "/epoch=2999.ckpt", [](std::string* pkl) {
    const std::string a = "DanceDecoder.seqTransDecoder.stack.3.linear1.bias";
    const std::string b = "DanceDecoder.seqTransDecoder.stack.3.linear2.bias";
    const std::string tmp = "DanceDecoder.seqTransDecoder.stack.3.linearX.bias";
    testing::ReplaceSameLength(pkl, a, tmp);
    testing::ReplaceSameLength(pkl, b, a);
    testing::ReplaceSameLength(pkl, tmp, b);
  });
  ConvertOptions o = GoldenOptions();
  o.global_checkpoint = dir_ + "/epoch=2999.ckpt";
  ExpectError(ConvertCheckpoints(o, dir_ + "/out"),
              {"epoch=2999.ckpt", "stack.3.linear1.bias", "(64,)", "(128,)"});
}

TEST_F(ConvertRejects, UnexpectedTensor) {
  testing::EditedCopy(GlobalCkpt(), dir_ + "/epoch=2999.ckpt", [](std::string* pkl) {
    // diffusion.model.* -> DanceDecoder.model.* style duplicate: an extra network key.
    testing::ReplaceSameLength(pkl, "diffusion.model.final_layer.bias",
                               "DanceDecoder.fin_layer_xx.bias__");
  });
  ConvertOptions o = GoldenOptions();
  o.global_checkpoint = dir_ + "/epoch=2999.ckpt";
  ExpectError(ConvertCheckpoints(o, dir_ + "/out"), {"unexpected tensor", "fin_layer_x"});
}

// Random byte damage inside a real data.pkl, re-zipped so the CRC is valid: the converter must
// either reject it with a clear error naming the file or produce a bundle that opens; never
// crash. (Damage the CRC would catch is covered by CorruptedBytes.)
TEST_F(ConvertRejects, DamagedPickleInsideAValidArchive) {
  const auto records = testing::ReadZip(GlobalCkpt());
  const std::string pkl_name = "epoch=2999/data.pkl";
  const std::string pkl = records.at(pkl_name);
  std::mt19937 rng(99);
  int rejected = 0;
  constexpr int kTrials = 12;
  for (int trial = 0; trial < kTrials; ++trial) {
    auto damaged = records;
    std::string& p = damaged[pkl_name];
    // Damage the state_dict part (the first ~160 KB), where it matters.
    for (int i = 0; i < 3; ++i) p[rng() % 160000] = static_cast<char>(rng());
    const std::string path = dir_ + "/damaged.ckpt";
    testing::WriteZip(path, damaged);
    ConvertOptions o = GoldenOptions();
    o.global_checkpoint = path;
    auto r = ConvertCheckpoints(o, dir_ + "/out.safetensors");
    if (!r.ok()) {
      ++rejected;
      EXPECT_NE(r.status().message().find("damaged.ckpt"), std::string::npos)
          << r.status().ToString();
    } else {
      EXPECT_TRUE(Bundle::Open(dir_ + "/out.safetensors").ok());
    }
  }
  EXPECT_GT(rejected, 0);
}

TEST_F(ConvertRejects, MissingFilesAndFlags) {
  ConvertOptions o = GoldenOptions();
  o.global_checkpoint = dir_ + "/nope.ckpt";
  auto r = ConvertCheckpoints(o, dir_ + "/out");
  ExpectError(r, {"nope.ckpt"});
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound);
  o = GoldenOptions();
  o.normalizer = "";
  ExpectError(ConvertCheckpoints(o, dir_ + "/out"), {"--normalizer"});
  ExpectError(ConvertCheckpoints(GoldenOptions(), ""), {"--output"});
  o = GoldenOptions();
  o.skeleton = dir_ + "/none.npy";
  ExpectError(ConvertCheckpoints(o, dir_ + "/out"), {"none.npy"});
}

}  // namespace
}  // namespace lodge::bundle
