// The files of a finished job (issue #5 item 4), written into one output directory by
// `lodge generate` and by the cluster's `lodge submit`/`get` path:
//
//   <dir>/<basename>.npy          the motion (T, 139) float32 (motion.h)
//   <dir>/<basename>.bvh          if kBvh is chosen (bvh.h)
//   <dir>/<basename>.npz          if kSmplxNpz is chosen (export.h)
//   <dir>/<basename>_joints.npy   if kJoints is chosen, + <basename>_joints.json (export.h)
//   <dir>/<basename>.json         the sidecar JSON text, if the caller gives one (its content
//                                 belongs to the pipeline: seed, model hash, timings, ...)
//   <dir>/<basename>.mp4          if video is asked (video.h), + <basename>.gif with gif
//
// The directory is created if missing. Every file is written atomically; on the first error
// the function stops and returns it (files already written stay, and are listed nowhere).
//
// Thread safety: re-entrant; concurrent calls must use different directories or basenames.
#ifndef LODGE_COMMON_MOTION_EXPORT_JOB_OUTPUTS_H_
#define LODGE_COMMON_MOTION_EXPORT_JOB_OUTPUTS_H_

#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/motion/motion.h"
#include "common/motion/skeleton.h"
#include "common/motion_export/export.h"
#include "common/motion_export/video.h"

namespace lodge::motion {

struct JobOutputOptions {
  std::string basename = "dance";
  std::vector<ExportFormat> formats;  // any subset, in any order
  ExportOptions exports;              // the smplx-npz up axis
  std::string sidecar_json;           // empty: no sidecar
  bool video = false;
  bool gif = false;      // with video: also <basename>.gif
  RenderOptions render;  // audio_path (the song), size, ffmpeg; gif_path is set here
};

struct JobOutputFiles {
  std::string motion;
  std::vector<std::string> exports;  // in the order written
  std::string sidecar;               // empty if none
  std::string video;                 // empty if none
  std::string gif;                   // empty if none
  // Every path above, in the order written.
  std::vector<std::string> all;
};

StatusOr<JobOutputFiles> WriteJobOutputs(const std::string& dir, const Motion& motion,
                                         const Skeleton& skeleton, const JobOutputOptions& options);

}  // namespace lodge::motion

#endif  // LODGE_COMMON_MOTION_EXPORT_JOB_OUTPUTS_H_
