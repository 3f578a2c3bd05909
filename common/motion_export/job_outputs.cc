#include "common/motion_export/job_outputs.h"

#include "common/base/file_util.h"
#include "common/base/npy.h"

namespace lodge::motion {

StatusOr<JobOutputFiles> WriteJobOutputs(const std::string& dir, const Motion& motion,
                                         const Skeleton& skeleton,
                                         const JobOutputOptions& options) {
  if (options.basename.empty() || options.basename.find('/') != std::string::npos)
    return InvalidArgumentError("job outputs: basename '" + options.basename +
                                "' must be a non-empty file name without '/'");
  LODGE_RETURN_IF_ERROR(ValidateMotion(motion.data.data(), motion.frames, "job outputs motion"));
  LODGE_RETURN_IF_ERROR(MakeDirectories(dir));
  const std::string base = dir + "/" + options.basename;
  JobOutputFiles files;

  files.motion = base + ".npy";
  LODGE_RETURN_IF_ERROR(
      WriteNpy(files.motion, MakeNpyFloat32({motion.frames, kMotionDims}, motion.data.data())));
  files.all.push_back(files.motion);

  for (ExportFormat f : options.formats) {
    const std::string path =
        f == ExportFormat::kJoints ? base + "_joints.npy" : base + ExportFormatExtension(f);
    LODGE_ASSIGN_OR_RETURN(std::vector<std::string> written,
                           ExportMotion(f, path, skeleton, motion, options.exports));
    for (auto& w : written) {
      files.exports.push_back(w);
      files.all.push_back(w);
    }
  }
  if (!options.sidecar_json.empty()) {
    files.sidecar = base + ".json";
    LODGE_RETURN_IF_ERROR(WriteFileAtomically(files.sidecar, options.sidecar_json));
    files.all.push_back(files.sidecar);
  }
  if (options.video) {
    RenderOptions render = options.render;
    render.gif_path = options.gif ? base + ".gif" : "";
    files.video = base + ".mp4";
    LODGE_RETURN_IF_ERROR(RenderVideo(skeleton, motion, files.video, render));
    files.all.push_back(files.video);
    if (options.gif) {
      files.gif = render.gif_path;
      files.all.push_back(files.gif);
    }
  }
  return files;
}

}  // namespace lodge::motion
