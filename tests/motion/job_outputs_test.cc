// WriteJobOutputs: the files a finished job's directory holds.
#include "common/motion_export/job_outputs.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "common/base/file_util.h"
#include "tests/motion/test_motions.h"
#include "tests/util/test_util.h"

namespace lodge::motion {
namespace {

TEST(JobOutputs, WritesMotionExportsAndSidecar) {
  const std::string dir = ::lodge::testing::ScratchDir() + "/job-7";  // created by the call
  const Motion m = testing::PosedMotion(12);
  JobOutputOptions o;
  o.basename = "song";
  o.formats = {ExportFormat::kBvh, ExportFormat::kSmplxNpz, ExportFormat::kJoints};
  o.sidecar_json = "{\"seed\": 1}";
  auto files = WriteJobOutputs(dir, m, DefaultSkeleton(), o);
  ASSERT_TRUE(files.ok()) << files.status().ToString();
  EXPECT_EQ(files->motion, dir + "/song.npy");
  EXPECT_EQ(files->exports,
            (std::vector<std::string>{dir + "/song.bvh", dir + "/song.npz",
                                      dir + "/song_joints.npy", dir + "/song_joints.json"}));
  EXPECT_EQ(files->sidecar, dir + "/song.json");
  EXPECT_TRUE(files->video.empty());
  EXPECT_EQ(files->all.size(), 6u);
  for (const auto& f : files->all) EXPECT_TRUE(std::filesystem::is_regular_file(f)) << f;
  // The motion file round-trips bit for bit.
  auto back = LoadMotionNpy(files->motion);
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->data, m.data);
  EXPECT_EQ(*ReadFileString(files->sidecar), o.sidecar_json);
}

TEST(JobOutputs, RejectsBadBasenameAndBadMotion) {
  const std::string dir = ::lodge::testing::ScratchDir();
  JobOutputOptions o;
  o.basename = "a/b";
  EXPECT_EQ(WriteJobOutputs(dir, testing::PosedMotion(3), DefaultSkeleton(), o).status().code(),
            StatusCode::kInvalidArgument);
  o.basename = "ok";
  Motion bad = testing::PosedMotion(3);
  bad.data[5] = INFINITY;
  auto r = WriteJobOutputs(dir, bad, DefaultSkeleton(), o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("frame 0, dim 5"), std::string::npos) << r.status().message();
}

}  // namespace
}  // namespace lodge::motion
