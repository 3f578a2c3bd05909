// The software renderer (scene.h) and the ffmpeg driver's error handling (video.h). The
// encode-and-probe test with real ffmpeg runs is in video_integration_test.cc.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "common/motion/fk.h"
#include "common/motion/rotation.h"
#include "common/motion_export/scene.h"
#include "common/motion_export/video.h"
#include "tests/motion/test_motions.h"
#include "tests/util/test_util.h"

namespace lodge::motion {
namespace {

// A pixel belongs to the figure if it is bright (joint spheres, head, grey spine) or clearly
// saturated (orange left / blue right limbs); the sky and floor are dark and grey-blue.
bool IsFigure(const uint8_t* p) {
  const int mx = std::max({p[0], p[1], p[2]}), mn = std::min({p[0], p[1], p[2]});
  return mx > 200 || (mx - mn > 90);
}

void WritePpm(const std::string& path, const std::vector<uint8_t>& rgb, int w, int h) {
  std::ofstream f(path, std::ios::binary);
  f << "P6\n" << w << " " << h << "\n255\n";
  f.write(reinterpret_cast<const char*>(rgb.data()), static_cast<std::streamsize>(rgb.size()));
}

TEST(Scene, FigureIsDrawnWhereItsJointsProject) {
  const Motion m = testing::PosedMotion(60);
  const FkResult fk = ForwardKinematics(DefaultSkeleton(), m);
  SceneOptions o;
  SceneRenderer r(o, fk);
  std::vector<uint8_t> rgb(o.width * o.height * 3);
  for (int64_t t : {0, 45}) {
    r.RenderFrame(t, rgb.data());
    WritePpm(::lodge::testing::ScratchDir() + "/frame.ppm", rgb, o.width, o.height);
    int hits = 0;
    for (int j = 0; j < kNumBodyJoints; ++j) {
      float sx, sy;
      ASSERT_TRUE(r.Project(t, &fk.joints[(t * kNumBodyJoints + j) * 3], &sx, &sy));
      ASSERT_GT(sx, 0);
      ASSERT_LT(sx, o.width);
      ASSERT_GT(sy, 0);
      ASSERT_LT(sy, o.height);
      // Within 2 px of the projection (a nearer bone's shaded rim may cover the exact pixel).
      bool hit = false;
      for (int dy = -2; dy <= 2; ++dy)
        for (int dx = -2; dx <= 2; ++dx) {
          const int x = static_cast<int>(sx) + dx, y = static_cast<int>(sy) + dy;
          hit = hit || IsFigure(&rgb[(y * o.width + x) * 3]);
        }
      hits += hit;
    }
    EXPECT_GE(hits, 21) << "frame " << t << ": joints drawn at their projections";
    // Far from the dancer: background only (top-left sky, bottom-left floor).
    EXPECT_FALSE(IsFigure(&rgb[(5 * o.width + 5) * 3]));
    EXPECT_FALSE(IsFigure(&rgb[((o.height - 5) * o.width + 5) * 3]));
  }
  // The raised left hand is above the head on screen, the lowered right hand below the chest.
  float hx, hy, lx, ly, rx, ry;
  ASSERT_TRUE(r.Project(0, &fk.joints[15 * 3], &hx, &hy));
  ASSERT_TRUE(r.Project(0, &fk.joints[20 * 3], &lx, &ly));
  ASSERT_TRUE(r.Project(0, &fk.joints[21 * 3], &rx, &ry));
  EXPECT_LT(ly, hy);
  EXPECT_GT(ry, hy + 100);
  // Facing the camera: the body's left (+x) is on screen right.
  EXPECT_GT(lx, rx);
}

TEST(Video, FfmpegArgumentsEncodeH264WithPaddedAudio) {
  RenderOptions o;
  o.audio_path = "song.wav";
  const auto a = FfmpegArguments(o, 104, "out.tmp", "");
  auto has = [&](const std::string& k, const std::string& v) {
    for (size_t i = 0; i + 1 < a.size(); ++i)
      if (a[i] == k && a[i + 1] == v) return true;
    return false;
  };
  EXPECT_TRUE(has("-c:v", "libx264"));
  EXPECT_TRUE(has("-pix_fmt", "yuv420p"));
  EXPECT_TRUE(has("-pix_fmt", "rgb24"));
  EXPECT_TRUE(has("-framerate", "30"));
  EXPECT_TRUE(has("-af", "apad"));
  EXPECT_TRUE(has("-t", "3.466667"));
  EXPECT_TRUE(has("-i", "song.wav"));
}

TEST(Video, ClearErrors) {
  const Motion m = testing::PosedMotion(10);
  const std::string dir = ::lodge::testing::ScratchDir();
  RenderOptions o;
  o.scene.width = 64;
  o.scene.height = 48;
  // ffmpeg missing.
  o.ffmpeg = "lodge-no-such-ffmpeg";
  Status s = RenderVideo(DefaultSkeleton(), m, dir + "/a.mp4", o);
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition) << s.ToString();
  EXPECT_NE(s.message().find("ffmpeg"), std::string::npos);
  // ffmpeg failing: a stand-in that prints to stderr and exits 1.
  const std::string fake = dir + "/fake-ffmpeg";
  std::ofstream(fake) << "#!/bin/sh\necho 'fake ffmpeg: encoder exploded' >&2\nexit 1\n";
  std::filesystem::permissions(fake, std::filesystem::perms::owner_all);
  o.ffmpeg = fake;
  s = RenderVideo(DefaultSkeleton(), m, dir + "/b.mp4", o);
  EXPECT_EQ(s.code(), StatusCode::kInternal) << s.ToString();
  EXPECT_NE(s.message().find("encoder exploded"), std::string::npos) << s.message();
  EXPECT_FALSE(std::filesystem::exists(dir + "/b.mp4"));
  for (const auto& e : std::filesystem::directory_iterator(dir))
    EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos) << "left behind: " << e.path();
  // Unwritable / missing output directory, missing audio, odd size.
  o.ffmpeg = "ffmpeg";
  s = RenderVideo(DefaultSkeleton(), m, "/nonexistent-dir/c.mp4", o);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("/nonexistent-dir/c.mp4"), std::string::npos) << s.message();
  o.audio_path = dir + "/missing.wav";
  s = RenderVideo(DefaultSkeleton(), m, dir + "/d.mp4", o);
  EXPECT_EQ(s.code(), StatusCode::kNotFound) << s.ToString();
  EXPECT_NE(s.message().find("missing.wav"), std::string::npos);
  o.audio_path.clear();
  o.scene.width = 65;
  s = RenderVideo(DefaultSkeleton(), m, dir + "/e.mp4", o);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  // NaN rotations.
  Motion bad = m;
  bad.data[2 * kMotionDims + 20] = NAN;
  o.scene.width = 64;
  s = RenderVideo(DefaultSkeleton(), bad, dir + "/f.mp4", o);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("frame 2"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace lodge::motion
