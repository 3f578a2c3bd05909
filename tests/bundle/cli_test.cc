// `lodge convert` through the real binary: exit codes and messages for good and bad input.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>

#include "common/base/file_util.h"
#include "common/bundle/bundle.h"
#include "common/bundle/tensor_names.h"
#include "tests/bundle/bundle_test_util.h"
#include "tests/util/test_util.h"

namespace lodge::bundle {
namespace {

struct RunResult {
  int exit_code = -1;
  std::string output;  // stdout + stderr
};

RunResult RunLodge(const std::string& args) {
  RunResult r;
  const std::string cmd = std::string("'") + LODGE_CLI_PATH + "' " + args + " 2>&1";
  std::FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string Q(const std::string& s) { return "'" + s + "'"; }
std::string Golden(const std::string& rel) { return Q(lodge::testing::TestDataPath("golden/" + rel)); }
std::string GoldenArgs() {
  return "convert --global " + Golden("tiny_global/epoch=2999.ckpt") + " --local " +
         Golden("tiny_local/epoch=299.ckpt") + " --normalizer " +
         Golden("normalizer/Normalizer.pth");
}

TEST(ConvertCli, ConvertsTheGoldenCheckpoints) {
  const std::string out = lodge::testing::ScratchDir() + "/m.safetensors";
  const RunResult r = RunLodge(GoldenArgs() + " -o " + Q(out));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  auto b = Bundle::Open(out);
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  EXPECT_FALSE((*b)->untrained());
}

TEST(ConvertCli, MissingFlagsExitWithUsageError) {
  const std::string out = lodge::testing::ScratchDir() + "/m.safetensors";
  RunResult r = RunLodge("convert --global " + Golden("tiny_global/epoch=2999.ckpt") + " -o " + Q(out));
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
  RunResult r = RunLodge(base + " --local " + Q(dir + "/cut.ckpt"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("cut.ckpt"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("DATA_LOSS"), std::string::npos) << r.output;

  r = RunLodge(base + " --local " + Golden("tiny_global/epoch=2999.ckpt"));  // wrong kind
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("--local"), std::string::npos) << r.output;

  r = RunLodge(base + " --local " + Q(dir + "/absent.ckpt"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("absent.ckpt"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/out.safetensors"));
}

TEST(ConvertCli, RandomTinyIsMarkedUntrained) {
  const std::string out = lodge::testing::ScratchDir() + "/models/new/r.safetensors";  // dirs made
  const RunResult r = RunLodge("convert --random --preset tiny --seed 3 -o " + Q(out));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("UNTRAINED"), std::string::npos) << r.output;
  auto b = Bundle::Open(out);
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  EXPECT_TRUE((*b)->untrained());
}

}  // namespace
}  // namespace lodge::bundle
