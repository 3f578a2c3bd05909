// `RenderVideo` with the real ffmpeg: ffprobe must report a video lasting exactly T/30 s and
// an audio track of the same length within one frame, whether the song is longer (trimmed)
// or shorter (padded with silence) than the motion. Label: integration.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "common/base/file_util.h"
#include "common/motion_export/job_outputs.h"
#include "common/motion_export/video.h"
#include "tests/util/test_util.h"

namespace lodge::motion {
namespace {

bool Run(const std::string& cmd) { return std::system(cmd.c_str()) == 0; }

bool HaveFfmpeg() {
  return Run("ffmpeg -version >/dev/null 2>&1 && ffprobe -version >/dev/null 2>&1");
}

// Stream durations by codec_type from ffprobe's JSON.
std::map<std::string, double> Durations(const std::string& file, const std::string& dir) {
  const std::string json = dir + "/probe.json";
  EXPECT_TRUE(Run(
      "ffprobe -v error -show_entries stream=codec_type,duration,codec_name,pix_fmt -of json '" +
      file + "' > '" + json + "'"));
  std::map<std::string, double> d;
  auto text = ReadFileString(json);
  if (!text.ok()) return d;
  const nlohmann::json probe = nlohmann::json::parse(*text);
  for (const auto& s : probe["streams"]) {
    d[s["codec_type"].get<std::string>()] = std::stod(s["duration"].get<std::string>());
    if (s["codec_type"] == "video" && file.ends_with(".mp4")) {
      EXPECT_EQ(s["codec_name"], "h264");
      EXPECT_EQ(s["pix_fmt"], "yuv420p");
    }
  }
  return d;
}

Motion RealMotion() {
  auto m = LoadMotionNpy(::lodge::testing::TestDataPath("motion/dance_104.npy"));
  EXPECT_TRUE(m.ok()) << m.status().ToString();
  return *m;
}

void CheckSong(double song_seconds) {
  if (!HaveFfmpeg()) GTEST_SKIP() << "ffmpeg/ffprobe (Debian package ffmpeg) not installed";
  const std::string dir = ::lodge::testing::ScratchDir();
  const std::string song = dir + "/song.wav";
  ASSERT_TRUE(
      Run("ffmpeg -hide_banner -loglevel error -y -f lavfi -i sine=frequency=330:duration=" +
          std::to_string(song_seconds) + " '" + song + "'"));
  const Motion m = RealMotion();
  RenderOptions o;
  o.scene.width = 320;
  o.scene.height = 180;
  o.audio_path = song;
  o.gif_path = dir + "/dance.gif";
  const Status s = RenderVideo(DefaultSkeleton(), m, dir + "/dance.mp4", o);
  ASSERT_TRUE(s.ok()) << s.ToString();
  const double motion_seconds = static_cast<double>(m.frames) / kMotionFps;
  const double frame = 1.0 / kMotionFps;
  const auto d = Durations(dir + "/dance.mp4", dir);
  ASSERT_TRUE(d.count("video") && d.count("audio"));
  EXPECT_NEAR(d.at("video"), motion_seconds, frame);
  EXPECT_NEAR(d.at("audio"), motion_seconds, frame);
  EXPECT_NEAR(d.at("audio"), d.at("video"), frame);
  // The video has exactly T frames.
  ASSERT_TRUE(
      Run("ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=nb_read_frames "
          "-of csv=p=0 '" +
          dir + "/dance.mp4' > '" + dir + "/n.txt'"));
  EXPECT_EQ(std::stoll(*ReadFileString(dir + "/n.txt")), m.frames);
  // And a GIF preview exists.
  const auto g = Durations(dir + "/dance.gif", dir);
  EXPECT_NEAR(g.at("video"), motion_seconds, 0.1);
}

TEST(VideoIntegration, LongerSongIsTrimmedToTheMotion) { CheckSong(6.0); }
TEST(VideoIntegration, ShorterSongIsPaddedToTheMotion) { CheckSong(1.5); }

TEST(VideoIntegration, SilentVideoHasNoAudioTrack) {
  if (!HaveFfmpeg()) GTEST_SKIP() << "ffmpeg/ffprobe (Debian package ffmpeg) not installed";
  const std::string dir = ::lodge::testing::ScratchDir();
  const Motion m = RealMotion();
  RenderOptions o;
  o.scene.width = 160;
  o.scene.height = 90;
  ASSERT_TRUE(RenderVideo(DefaultSkeleton(), m, dir + "/silent.mp4", o).ok());
  const auto d = Durations(dir + "/silent.mp4", dir);
  EXPECT_EQ(d.count("audio"), 0u);
  EXPECT_NEAR(d.at("video"), static_cast<double>(m.frames) / kMotionFps, 1.0 / kMotionFps);
}

}  // namespace
}  // namespace lodge::motion

namespace lodge::motion {
namespace {

TEST(VideoIntegration, JobOutputsWithVideoAndGif) {
  if (!HaveFfmpeg()) GTEST_SKIP() << "ffmpeg/ffprobe (Debian package ffmpeg) not installed";
  const std::string dir = ::lodge::testing::ScratchDir();
  JobOutputOptions o;
  o.formats = {ExportFormat::kBvh};
  o.video = true;
  o.gif = true;
  o.render.scene.width = 160;
  o.render.scene.height = 90;
  auto files = WriteJobOutputs(dir + "/job", RealMotion(), DefaultSkeleton(), o);
  ASSERT_TRUE(files.ok()) << files.status().ToString();
  EXPECT_EQ(files->video, dir + "/job/dance.mp4");
  EXPECT_EQ(files->gif, dir + "/job/dance.gif");
  EXPECT_EQ(files->all.size(), 4u);
  for (const auto& f : files->all) EXPECT_TRUE(std::filesystem::is_regular_file(f)) << f;
  // Only the outputs: no temporary or log files left in the directory.
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir + "/job")) {
    ++n;
    EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos) << e.path();
  }
  EXPECT_EQ(n, 4);
}

}  // namespace
}  // namespace lodge::motion
