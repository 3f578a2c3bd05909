// `lodge convert` through the real binary: exit codes and messages for good and bad input.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "common/base/file_util.h"
#include "common/bundle/bundle.h"
#include "common/bundle/tensor_names.h"
#include "tests/bundle/bundle_test_util.h"
#include "tests/bundle/torch_test_writer.h"
#include "tests/util/test_util.h"

namespace lodge::bundle {
namespace {

using ::lodge::testing::CommandResult;
std::string Q(const std::string& s) { return ::lodge::testing::ShellQuote(s); }

CommandResult RunLodge(const std::string& args) {
  return ::lodge::testing::RunCommand(LODGE_CLI_PATH, args);
}
std::string Golden(const std::string& rel) {
  return Q(lodge::testing::TestDataPath("golden/" + rel));
}
std::string GoldenArgs() {
  return "convert --global " + Golden("tiny_global/epoch=2999.ckpt") + " --local " +
         Golden("tiny_local/epoch=299.ckpt") + " --normalizer " +
         Golden("normalizer/Normalizer.pth");
}

TEST(ConvertCli, ConvertsTheGoldenCheckpoints) {
  const std::string out = lodge::testing::ScratchDir() + "/m.safetensors";
  const CommandResult r = RunLodge(GoldenArgs() + " -o " + Q(out));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  auto b = Bundle::Open(out);
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  EXPECT_FALSE((*b)->untrained());
}

TEST(ConvertCli, MissingFlagsExitWithUsageError) {
  const std::string out = lodge::testing::ScratchDir() + "/m.safetensors";
  CommandResult r =
      RunLodge("convert --global " + Golden("tiny_global/epoch=2999.ckpt") + " -o " + Q(out));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--local"), std::string::npos) << r.output;
  r = RunLodge(GoldenArgs());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--output"), std::string::npos) << r.output;
  r = RunLodge("convert --random -o " + Q(out));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--preset"), std::string::npos) << r.output;
  r = RunLodge("convert --random --preset huge -o " + Q(out));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("huge"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST(ConvertCli, BadInputsExitNonZeroNamingTheFile) {
  const std::string dir = lodge::testing::ScratchDir();
  auto bytes = ReadFileBytes(lodge::testing::TestDataPath("golden/tiny_local/epoch=299.ckpt"));
  ASSERT_TRUE(bytes.ok());
  ASSERT_TRUE(WriteFileAtomically(dir + "/cut.ckpt", bytes->data(), bytes->size() / 3).ok());
  const std::string base = "convert --global " + Golden("tiny_global/epoch=2999.ckpt") +
                           " --normalizer " + Golden("normalizer/Normalizer.pth") + " -o " +
                           Q(dir + "/out.safetensors");
  CommandResult r = RunLodge(base + " --local " + Q(dir + "/cut.ckpt"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("cut.ckpt"), std::string::npos) << r.output;
  // "lodge convert: <what>": the status code name is for logs (--log-level debug), not people.
  EXPECT_NE(r.output.find("lodge convert: "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("truncated"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("DATA_LOSS"), std::string::npos) << r.output;

  r = RunLodge(base + " --local " + Golden("tiny_global/epoch=2999.ckpt"));  // wrong kind
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("--local"), std::string::npos) << r.output;

  // Corrupted bytes (CRC), a zip that is not a checkpoint, a checkpoint with a tensor missing.
  for (size_t i = 4000; i < 4010; ++i) (*bytes)[i] ^= 0x33;
  ASSERT_TRUE(WriteFileAtomically(dir + "/flipped.ckpt", bytes->data(), bytes->size()).ok());
  r = RunLodge(base + " --local " + Q(dir + "/flipped.ckpt"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("flipped.ckpt"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("corrupted"), std::string::npos) << r.output;
  testing::WriteZip(dir + "/other.zip", {{"x/y.txt", "hello"}});
  r = RunLodge(base + " --local " + Q(dir + "/other.zip"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("other.zip"), std::string::npos) << r.output;
  testing::EditedCopy(lodge::testing::TestDataPath("golden/tiny_local/epoch=299.ckpt"),
                      dir + "/epoch=299.ckpt", [](std::string* pkl) {
                        testing::ReplaceSameLength(pkl, "DanceDecoder.refine_final_layer1.bias",
                                                   "DanceDecoder.refine_final_layer1.zzzz");
                      });
  r = RunLodge(base + " --local " + Q(dir + "/epoch=299.ckpt"));
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("DanceDecoder.refine_final_layer1.bias"), std::string::npos) << r.output;

  r = RunLodge(base + " --local " + Q(dir + "/absent.ckpt"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("absent.ckpt"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/out.safetensors"));
}

TEST(ConvertCli, RandomTinyIsMarkedUntrained) {
  const std::string out = lodge::testing::ScratchDir() + "/models/new/r.safetensors";  // dirs made
  const CommandResult r = RunLodge("convert --random --preset tiny --seed 3 -o " + Q(out));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("UNTRAINED"), std::string::npos) << r.output;
  auto b = Bundle::Open(out);
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  EXPECT_TRUE((*b)->untrained());
}

}  // namespace
}  // namespace lodge::bundle
