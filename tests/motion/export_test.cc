// SMPL-X npz (read back by numpy), joints .npy/.json, and the export dispatcher.
#include "common/motion_export/export.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "common/base/file_util.h"
#include "common/motion/rotation.h"
#include "tests/util/test_util.h"

namespace lodge::motion {
namespace {

using ::lodge::testing::LoadNpy;

constexpr const char* kPython = "/usr/bin/python3";

Motion RealMotion() {
  const NpyArray a = LoadNpy("golden/sampler_global_ddim/output_files.npy");
  return *MotionFromArray(a.data<float>(), a.shape[1], "output_files[0]");
}

bool HaveNumpy() {
  return std::filesystem::exists(kPython) &&
         std::system((std::string(kPython) + " -c 'import numpy' >/dev/null 2>&1").c_str()) == 0;
}

TEST(SmplxNpz, NumpyReadsKeysShapesAndValues) {
  if (!HaveNumpy()) GTEST_SKIP() << "/usr/bin/python3 with numpy (python3-numpy) is not installed";
  const std::string dir = ::lodge::testing::ScratchDir();
  const Motion m = RealMotion();
  const std::string npz = dir + "/dance.npz";
  ASSERT_TRUE(WriteSmplxNpz(npz, DefaultSkeleton(), m).ok());
  // numpy opens the archive, lists its keys with shapes/dtypes, and re-saves each member as a
  // plain .npy that we compare value by value.
  const std::string script =
      "import numpy as np, json, sys\n"
      "z = np.load(sys.argv[1])\n"
      "info = {k: [list(z[k].shape), z[k].dtype.str] + ([str(z[k])] if z[k].dtype.kind == 'U' else "
      "[])\n"
      "        for k in z.files}\n"
      "for k in z.files:\n"
      "    if z[k].dtype.kind != 'U': np.save(sys.argv[2] + '/' + k + '.npy', z[k])\n"
      "open(sys.argv[2] + '/info.json', 'w').write(json.dumps(info))\n";
  std::ofstream(dir + "/read.py") << script;
  const std::string cmd = std::string(kPython) + " " + dir + "/read.py " + npz + " " + dir;
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  auto info_text = ReadFileString(dir + "/info.json");
  ASSERT_TRUE(info_text.ok());
  const auto info = nlohmann::json::parse(*info_text);
  const int64_t T = m.frames;
  EXPECT_EQ(info.size(), 10u) << info.dump();
  EXPECT_EQ(info["transl"], nlohmann::json::parse("[[" + std::to_string(T) + ", 3], \"<f4\"]"));
  EXPECT_EQ(info["global_orient"],
            nlohmann::json::parse("[[" + std::to_string(T) + ", 3], \"<f4\"]"));
  EXPECT_EQ(info["body_pose"], nlohmann::json::parse("[[" + std::to_string(T) + ", 63], \"<f4\"]"));
  EXPECT_EQ(info["betas"], nlohmann::json::parse("[[1, 10], \"<f4\"]"));
  EXPECT_EQ(info["gender"], nlohmann::json::parse("[[], \"<U7\", \"neutral\"]"));
  EXPECT_EQ(info["surface_model_type"], nlohmann::json::parse("[[], \"<U5\", \"smplx\"]"));
  EXPECT_EQ(info["mocap_framerate"], nlohmann::json::parse("[[], \"<f8\"]"));
  EXPECT_EQ(info["poses"], nlohmann::json::parse("[[" + std::to_string(T) + ", 165], \"<f4\"]"));
  EXPECT_EQ(info["trans"], nlohmann::json::parse("[[" + std::to_string(T) + ", 3], \"<f4\"]"));
  EXPECT_EQ(info["mocap_frame_rate"], nlohmann::json::parse("[[], \"<f8\"]"));

  auto load = [&](const char* k) { return *ReadNpy(dir + "/" + k + ".npy"); };
  const NpyArray transl = load("transl"), go = load("global_orient"), bp = load("body_pose"),
                 betas = load("betas"), fps = load("mocap_framerate"), poses = load("poses"),
                 trans = load("trans");
  EXPECT_EQ(fps.data<double>()[0], 30.0);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(betas.data<float>()[i], 0.0f);
  for (int64_t t = 0; t < T; ++t) {
    for (int c = 0; c < 3; ++c) EXPECT_EQ(transl.data<float>()[3 * t + c], m.root(t)[c]);
    for (int j = 0; j < kNumBodyJoints; ++j) {
      float aa[3];
      Rot6dToAxisAngle(m.rot6d(t, j), aa);
      const float* got =
          j == 0 ? go.data<float>() + 3 * t : bp.data<float>() + 63 * t + 3 * (j - 1);
      for (int c = 0; c < 3; ++c) ASSERT_EQ(got[c], aa[c]) << "frame " << t << " joint " << j;
      // AMASS poses: the same axis-angles first, then zeros (jaw, eyes, hands).
      for (int c = 0; c < 3; ++c) ASSERT_EQ(poses.data<float>()[165 * t + 3 * j + c], aa[c]);
    }
    for (int k = 66; k < 165; ++k) ASSERT_EQ(poses.data<float>()[165 * t + k], 0.0f);
    for (int c = 0; c < 3; ++c) EXPECT_EQ(trans.data<float>()[3 * t + c], m.root(t)[c]);
  }
  // The axis-angle is a real pose, not zeros.
  double sum = 0;
  for (int64_t i = 0; i < bp.num_elements(); ++i) sum += std::fabs(bp.data<float>()[i]);
  EXPECT_GT(sum, 1.0);
}

TEST(Joints, NpyAndJsonHoldTheFkPositions) {
  const std::string dir = ::lodge::testing::ScratchDir();
  const Motion m = RealMotion();
  auto files = WriteJoints(dir + "/joints.npy", DefaultSkeleton(), m);
  ASSERT_TRUE(files.ok()) << files.status().ToString();
  ASSERT_EQ(files->size(), 2u);
  EXPECT_EQ((*files)[1], dir + "/joints.json");
  const FkResult fk = ForwardKinematics(DefaultSkeleton(), m);
  auto npy = ReadNpy(dir + "/joints.npy");
  ASSERT_TRUE(npy.ok());
  EXPECT_EQ(npy->shape, (std::vector<int64_t>{m.frames, 22, 3}));
  EXPECT_TRUE(::lodge::testing::AbsolutelyClose("joints.npy", npy->data<float>(), fk.joints.data(),
                                                npy->shape, 0.0));
  auto text = ReadFileString(dir + "/joints.json");
  ASSERT_TRUE(text.ok());
  const auto j = nlohmann::json::parse(*text);
  EXPECT_EQ(j["fps"], 30);
  EXPECT_EQ(j["units"], "m");
  EXPECT_EQ(j["up"], "y");
  EXPECT_EQ(j["num_frames"], m.frames);
  EXPECT_EQ(j["joint_names"].size(), 22u);
  EXPECT_EQ(j["joint_names"][20], "left_wrist");
  EXPECT_EQ(j["parents"][21], 19);
  ASSERT_EQ(j["frames"].size(), static_cast<size_t>(m.frames));
  double worst = 0;
  for (int64_t t = 0; t < m.frames; ++t)
    for (int k = 0; k < 22; ++k)
      for (int c = 0; c < 3; ++c)
        worst = std::max(
            worst, std::fabs(j["frames"][t][k][c].get<double>() - fk.joints[(t * 22 + k) * 3 + c]));
  EXPECT_LE(worst, 1e-5);
  EXPECT_EQ(j["contacts"][5][2].get<double>(), m.contacts(5)[2]);
}

TEST(Export, FormatsAndErrors) {
  EXPECT_EQ(*ParseExportFormat("bvh"), ExportFormat::kBvh);
  EXPECT_EQ(*ParseExportFormat("smplx-npz"), ExportFormat::kSmplxNpz);
  EXPECT_EQ(*ParseExportFormat("joints"), ExportFormat::kJoints);
  auto bad = ParseExportFormat("fbx");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("fbx"), std::string::npos);
  const Motion m = RealMotion();
  for (auto f : {ExportFormat::kBvh, ExportFormat::kSmplxNpz, ExportFormat::kJoints}) {
    const std::string path = std::string("/nonexistent-dir/out") + ExportFormatExtension(f);
    auto r = ExportMotion(f, path, DefaultSkeleton(), m);
    ASSERT_FALSE(r.ok()) << ExportFormatName(f);
    EXPECT_NE(r.status().message().find("/nonexistent-dir/out"), std::string::npos)
        << r.status().message();
  }
}

}  // namespace
}  // namespace lodge::motion
