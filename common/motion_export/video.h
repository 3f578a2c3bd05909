// `lodge render`: the dance as an H.264 video with the song, drawn on the CPU (scene.h) and
// encoded by the ffmpeg command-line tool (Debian package `ffmpeg`; no display needed).
//
// Frames are piped as raw 8-bit RGB (rgb24, 30 fps) to one ffmpeg process over a socket pair
// (writes use MSG_NOSIGNAL, so an ffmpeg that dies gives an error, not SIGPIPE). ffmpeg
// encodes libx264 / yuv420p (+faststart) and, with an audio file, muxes it as AAC, padded with
// silence (apad) or trimmed so that it lasts exactly the motion's T/30 s (`-t`). With a GIF
// path, the same process also writes a small looping preview (palette-optimised). Outputs are
// written to a unique "<path>.tmp.XXXXXX" (mkstemp) and renamed on success; on failure
// nothing is left behind and the error quotes the end of ffmpeg's stderr.
//
// Thread safety: RenderVideo is re-entrant (each call owns its renderer and process).
#ifndef LODGE_COMMON_MOTION_EXPORT_VIDEO_H_
#define LODGE_COMMON_MOTION_EXPORT_VIDEO_H_

#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/motion/motion.h"
#include "common/motion/skeleton.h"
#include "common/motion_export/scene.h"

namespace lodge::motion {

struct RenderOptions {
  SceneOptions scene;
  std::string audio_path;  // empty: silent video
  std::string gif_path;    // empty: no GIF preview
  int gif_width = 360;     // pixels (height keeps the aspect ratio)
  int gif_fps = 15;
  int crf = 20;                   // libx264 quality
  std::string ffmpeg = "ffmpeg";  // the executable (looked up on PATH)
};

// Builds ffmpeg's argument vector (exposed for tests and logs).
std::vector<std::string> FfmpegArguments(const RenderOptions& options, int64_t frames,
                                         const std::string& video_tmp, const std::string& gif_tmp);

// Renders and encodes. Errors: InvalidArgument (odd size, bad motion), NotFound (audio file,
// output directory), PermissionDenied (unwritable output directory), FailedPrecondition
// (ffmpeg missing), Internal (ffmpeg failed: its stderr tail).
Status RenderVideo(const Skeleton& skeleton, const Motion& motion, const std::string& output_path,
                   const RenderOptions& options);

}  // namespace lodge::motion

#endif  // LODGE_COMMON_MOTION_EXPORT_VIDEO_H_
