// `lodge eval` end to end: per-file values equal the golden features, the GT cache is used and
// invalidated, --compare prints every set, and bad input exits non-zero with a message naming
// the file (exit code and message pinned).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>

#include "common/base/npy.h"
#include "tests/util/test_util.h"

namespace lodge::eval {
namespace {

namespace fs = std::filesystem;
using testing::RunCommand;
using testing::ShellQuote;

constexpr char kGolden[] = "golden/metrics/";

// Writes sequences [first, first + n) of joints_small.npy as <dir>/seqNN.npy, keeping the
// first `joints` joints.
void WriteSequences(const std::string& dir, int first, int n, int joints = 24,
                    bool nan_in_first = false) {
  const NpyArray a = testing::LoadNpy(std::string(kGolden) + "joints_small.npy");
  const int64_t T = a.shape[1], J = a.shape[2];
  fs::create_directories(dir);
  for (int i = first; i < first + n; ++i) {
    std::vector<float> v;
    for (int64_t t = 0; t < T; ++t)
      for (int j = 0; j < joints; ++j)
        for (int c = 0; c < 3; ++c) v.push_back(a.data<float>()[((i * T + t) * J + j) * 3 + c]);
    if (nan_in_first && i == first) v[5 * joints * 3 + 4] = std::numeric_limits<float>::quiet_NaN();
    char name[32];
    std::snprintf(name, sizeof name, "/seq%02d.npy", i);
    ASSERT_TRUE(WriteNpy(dir + name, MakeNpyFloat32({T, joints, 3}, v.data())).ok());
  }
}

// (T, 35) feature files whose beat column holds the golden music beats, one per sequence.
void WriteBeatFeatures(const std::string& dir, int n) {
  const NpyArray beats = testing::LoadNpy(std::string(kGolden) + "bas_music_beats.npy");
  int64_t T = 0;
  for (int64_t k = 0; k < beats.num_elements(); ++k) T = std::max(T, beats.data<int64_t>()[k] + 1);
  std::vector<float> f(T * 35, 0.0f);
  for (int64_t k = 0; k < beats.num_elements(); ++k) f[beats.data<int64_t>()[k] * 35 + 34] = 1;
  fs::create_directories(dir);
  for (int i = 0; i < n; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "/seq%02d.npy", i);
    ASSERT_TRUE(WriteNpy(dir + name, MakeNpyFloat32({T, 35}, f.data())).ok());
  }
}

testing::CommandResult Eval(const std::string& args) {
  return RunCommand(LODGE_CLI_PATH, "eval " + args);
}

std::string Q(const std::string& s) { return ShellQuote(s); }

TEST(EvalCli, JsonPerFileValuesMatchGoldenAndCacheIsReused) {
  const std::string dir = testing::ScratchDir();
  WriteSequences(dir + "/gt", 0, 10);
  WriteBeatFeatures(dir + "/music", 10);
  const std::string args = "--pred " + Q(dir + "/gt") + " --gt " + Q(dir + "/gt") +
                           " --frames 240 --music " + Q(dir + "/music") + " --json --cache-dir " +
                           Q(dir + "/cache");
  const auto first = Eval(args);
  ASSERT_EQ(first.exit_code, 0) << first.output;
  const auto j = nlohmann::json::parse(first.output.substr(first.output.find('{')));
  EXPECT_FALSE(j["ground_truth"]["from_cache"].get<bool>());
  const NpyArray kin = testing::LoadNpy(std::string(kGolden) + "kinetic_lodge22.npy");
  const NpyArray man = testing::LoadNpy(std::string(kGolden) + "manual_lodge22.npy");
  std::ifstream in(testing::TestDataPath(std::string(kGolden) + "metrics.json"));
  const auto ref = nlohmann::json::parse(in)["bas"];
  const auto& files = j["sets"][0]["files"];
  ASSERT_EQ(files.size(), 10u);
  for (int i = 0; i < 10; ++i) {
    const auto k = files[i]["kinetic"].get<std::vector<float>>();
    const auto m = files[i]["geometric"].get<std::vector<float>>();
    EXPECT_TRUE(
        testing::RelativelyClose("kinetic", k.data(), kin.data<float>() + i * 66, {66}, 1e-6));
    for (int d = 0; d < 32; ++d) EXPECT_EQ(m[d], man.data<float>()[i * 32 + d]);
    EXPECT_NEAR(files[i]["bas"].get<double>(), ref["per_seq"][i]["ba_untruncated"].get<double>(),
                1e-15);
    EXPECT_NEAR(files[i]["bas_bailando_truncated"].get<double>(),
                ref["per_seq"][i]["ba_bailando_truncated"].get<double>(), 1e-15);
  }
  // Prediction == ground truth: FID 0 up to the square roots of the rounding-level eigenvalues
  // of a rank-9 66 x 66 covariance; diversities equal.
  const auto& s = j["sets"][0]["summary"];
  EXPECT_NEAR(s["fid_k"].get<double>(), 0.0, 1e-4);
  EXPECT_DOUBLE_EQ(s["div_k"].get<double>(), j["ground_truth"]["div_k"].get<double>());
  EXPECT_NEAR(s["bas"].get<double>(), ref["mean_untruncated"].get<double>(), 1e-15);

  const auto second = Eval(args);
  ASSERT_EQ(second.exit_code, 0) << second.output;
  const auto j2 = nlohmann::json::parse(second.output.substr(second.output.find('{')));
  EXPECT_TRUE(j2["ground_truth"]["from_cache"].get<bool>());
  EXPECT_EQ(j2["sets"], j["sets"]);

  // Another GT file set -> another key, scanned again.
  fs::remove(dir + "/gt/seq09.npy");
  const auto third = Eval(args);
  ASSERT_EQ(third.exit_code, 0) << third.output;
  const auto j3 = nlohmann::json::parse(third.output.substr(third.output.find('{')));
  EXPECT_FALSE(j3["ground_truth"]["from_cache"].get<bool>());
  EXPECT_EQ(j3["ground_truth"]["count"].get<int>(), 9);
}

TEST(EvalCli, CompareTablePrintsEverySet) {
  const std::string dir = testing::ScratchDir();
  WriteSequences(dir + "/gt", 0, 6);
  WriteSequences(dir + "/a", 6, 4);
  WriteSequences(dir + "/b", 2, 4);
  const auto r = Eval("--compare " + Q(dir + "/a") + " " + Q(dir + "/b") + " --gt " +
                      Q(dir + "/gt") + " --frames 200 --no-cache");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("FID_k"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("ground truth"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(dir + "/a "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(dir + "/b "), std::string::npos) << r.output;
}

TEST(EvalCli, EmptyFolderFailsNamingIt) {
  const std::string dir = testing::ScratchDir();
  WriteSequences(dir + "/gt", 0, 3);
  fs::create_directories(dir + "/empty");
  const auto r = Eval("--pred " + Q(dir + "/empty") + " --gt " + Q(dir + "/gt") + " --no-cache");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--pred: " + dir + "/empty: folder has no .npy files"), std::string::npos)
      << r.output;
}

TEST(EvalCli, MotionShorterThanFramesFailsNamingFile) {
  const std::string dir = testing::ScratchDir();
  WriteSequences(dir + "/gt", 0, 3);
  const auto r = Eval("--pred " + Q(dir + "/gt") + " --gt " + Q(dir + "/gt") + " --no-cache");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(dir + "/gt/seq00.npy: motion has 240 frames, shorter than --frames 1024"),
            std::string::npos)
      << r.output;
}

TEST(EvalCli, NanFailsNamingFileAndFrame) {
  const std::string dir = testing::ScratchDir();
  WriteSequences(dir + "/gt", 0, 3);
  WriteSequences(dir + "/pred", 0, 2, 24, /*nan_in_first=*/true);
  const auto r =
      Eval("--pred " + Q(dir + "/pred") + " --gt " + Q(dir + "/gt") + " --frames 200 --no-cache");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(dir + "/pred/seq00.npy: non-finite value at frame 5, joint 1, axis y"),
            std::string::npos)
      << r.output;
}

TEST(EvalCli, MissingSongFailsNamingMotionAndFolder) {
  const std::string dir = testing::ScratchDir();
  WriteSequences(dir + "/gt", 0, 3);
  WriteBeatFeatures(dir + "/music", 1);  // seq00 only
  const auto r = Eval("--pred " + Q(dir + "/gt") + " --gt " + Q(dir + "/gt") +
                      " --frames 200 --no-cache --music " + Q(dir + "/music"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find(dir +
                          "/gt/seq01.npy: no song for BAS: none of seq01.{wav,flac,ogg,"
                          "mp3,npy} in " +
                          dir + "/music"),
            std::string::npos)
      << r.output;
}

TEST(EvalCli, MismatchedJointCountsFail) {
  const std::string dir = testing::ScratchDir();
  WriteSequences(dir + "/gt", 0, 3, 24);
  WriteSequences(dir + "/pred", 3, 3, 22);
  const auto r =
      Eval("--pred " + Q(dir + "/pred") + " --gt " + Q(dir + "/gt") + " --frames 200 --no-cache");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("joint counts differ: " + dir +
                          "/pred/seq03.npy has 22 joints, the "
                          "ground truth files have 24"),
            std::string::npos)
      << r.output;
  // Within one set too.
  fs::copy_file(dir + "/pred/seq03.npy", dir + "/gt/seq09.npy");
  const auto r2 =
      Eval("--pred " + Q(dir + "/gt") + " --gt " + Q(dir + "/gt") + " --frames 200 --no-cache");
  EXPECT_EQ(r2.exit_code, 2) << r2.output;
  EXPECT_NE(r2.output.find("joint counts differ: " + dir + "/gt/seq00.npy has 24 joints, " + dir +
                           "/gt/seq09.npy has 22"),
            std::string::npos)
      << r2.output;
}

// (T, 139) motions with identity rotations and a swaying root, one per seed.
void WriteMotions(const std::string& dir, int n, int64_t T, bool nan_in_first = false) {
  fs::create_directories(dir);
  for (int i = 0; i < n; ++i) {
    std::vector<float> m(T * 139, 0.0f);
    for (int64_t t = 0; t < T; ++t) {
      float* f = m.data() + t * 139;
      f[4] = 0.1f * std::sin(0.3f * static_cast<float>(t) + static_cast<float>(i));
      f[5] = 1.2f + 0.02f * std::sin(0.7f * static_cast<float>(t * (i + 1)));
      f[6] = 0.1f * std::cos(0.2f * static_cast<float>(t) * static_cast<float>(i + 1));
      for (int k = 0; k < 22; ++k) {
        f[7 + 6 * k] = 1;
        f[7 + 6 * k + 4] = 1;
        f[7 + 6 * k + 2] = 0.3f * std::sin(0.1f * static_cast<float>(t * (k + 1)) + i);
      }
    }
    if (nan_in_first && i == 0) m[3 * 139 + 10] = std::numeric_limits<float>::quiet_NaN();
    char name[32];
    std::snprintf(name, sizeof name, "/m%02d.npy", i);
    ASSERT_TRUE(WriteNpy(dir + name, MakeNpyFloat32({T, 139}, m.data())).ok());
  }
}

TEST(EvalCli, MotionFilesGoThroughFk) {
  const std::string dir = testing::ScratchDir();
  WriteMotions(dir + "/gt", 5, 40);
  WriteMotions(dir + "/pred", 3, 45);
  const auto r = Eval("--pred " + Q(dir + "/pred") + " --gt " + Q(dir + "/gt") +
                      " --frames 32 --no-cache --json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output.substr(r.output.find('{')));
  EXPECT_EQ(j["ground_truth"]["count"].get<int>(), 5);
  ASSERT_EQ(j["sets"][0]["files"].size(), 3u);
  EXPECT_EQ(j["sets"][0]["files"][0]["frames"].get<int>(), 45);
  EXPECT_EQ(j["sets"][0]["files"][0]["kinetic"].size(), 66u);
  EXPECT_TRUE(j["sets"][0]["summary"]["fid_k"].is_number());
}

TEST(EvalCli, MotionWithNanFailsNamingFileFrameAndDim) {
  const std::string dir = testing::ScratchDir();
  WriteMotions(dir + "/gt", 3, 40);
  WriteMotions(dir + "/pred", 2, 40, /*nan_in_first=*/true);
  const auto r =
      Eval("--pred " + Q(dir + "/pred") + " --gt " + Q(dir + "/gt") + " --frames 32 --no-cache");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(dir + "/pred/m00.npy: non-finite value (nan) at frame 3, dim 10"),
            std::string::npos)
      << r.output;
}

}  // namespace
}  // namespace lodge::eval
