// Replays the fuzz seed corpus (tests/fuzz/corpus/<target>/) and every input a fuzzer once
// crashed on (tests/fuzz/regressions/<target>/) through the targets of fuzz_targets.h in the
// default build (no clang, no libFuzzer needed). Seeds must not crash; a regression input must
// give a clean error Status (it was a crash before its fix). A regression file may name the
// expected status code in its file name: "<anything>.<CODE_NAME>" e.g. "empty-shape.DATA_LOSS".
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "common/base/file_util.h"
#include "common/base/logging.h"
#include "tests/fuzz/fuzz_targets.h"
#include "tests/fuzz/lsan_suppressions.h"

namespace lodge::fuzz {
namespace {

namespace fs = std::filesystem;

std::vector<fs::path> FilesUnder(const fs::path& dir) {
  std::vector<fs::path> files;
  if (!fs::is_directory(dir)) return files;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.is_regular_file() && e.path().filename() != "README.md") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

Status RunFile(const Target& target, const fs::path& file) {
  auto bytes = ReadFileBytes(file.string());
  EXPECT_TRUE(bytes.ok()) << bytes.status().ToString();
  if (!bytes.ok()) return bytes.status();
  return target.fn(bytes->data(), bytes->size());
}

class FuzzReplay : public ::testing::TestWithParam<Target> {
 protected:
  static void SetUpTestSuite() { InitLogging(LogLevel::kError); }
};

TEST_P(FuzzReplay, SeedCorpusRunsCleanly) {
  const Target& t = GetParam();
  const auto files = FilesUnder(fs::path(LODGE_FUZZ_DIR) / "corpus" / t.name);
  ASSERT_FALSE(files.empty()) << "no seeds in tests/fuzz/corpus/" << t.name;
  int ok = 0;
  for (const auto& f : files) ok += RunFile(t, f).ok() ? 1 : 0;
  // Each corpus holds at least one valid input, so the target reaches past the first check.
  EXPECT_GT(ok, 0) << "no seed of " << t.name << " is accepted";
}

TEST_P(FuzzReplay, RegressionInputsGiveCleanErrors) {
  const Target& t = GetParam();
  for (const auto& f : FilesUnder(fs::path(LODGE_FUZZ_DIR) / "regressions" / t.name)) {
    SCOPED_TRACE(f.string());
    const Status st = RunFile(t, f);
    EXPECT_FALSE(st.ok()) << "a former crasher is now accepted";
    const std::string ext = f.extension().string();
    if (!ext.empty() && ext != ".bin") {
      EXPECT_EQ(StatusCodeName(st.code()), ext.substr(1)) << st.ToString();
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Targets, FuzzReplay, ::testing::ValuesIn(AllTargets()),
                         [](const ::testing::TestParamInfo<Target>& target) {
                           return std::string(target.param.name);
                         });

}  // namespace
}  // namespace lodge::fuzz
