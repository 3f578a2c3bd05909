// Motion exporters: BVH (bvh.h), SMPL-X parameters (.npz) and joint positions (.npy + .json),
// behind one entry point used by `lodge export` and the job-outputs helper (job_outputs.h).
//
// smplx-npz (the layout smplx / AIST++ / AMASS-style tools read; spec §3.4 "Rendering"):
//   transl          (T, 3)  float32  root translation d[4:7], metres, y up (SMPL-X adds it to
//                                    the posed pelvis J_0(betas), exactly like LODGE's FK)
//   global_orient   (T, 3)  float32  axis-angle of joint 0 (ax_from_6v, rotation.h)
//   body_pose       (T, 63) float32  axis-angle of joints 1..21
//   betas           (10,)   float32  zeros (LODGE uses the neutral shape, zero betas)
//   mocap_framerate ()      float64  30
//   (hands, jaw, eyes and expression are zero in LODGE and are not written.)
// joints: (T, 22, 3) float32 world joint positions (fk.h), metres, y up, as <stem>.npy and a
//   JSON for web viewers, <stem>.json:
//   {"format": "lodge-joints", "version": 1, "fps": 30, "units": "m", "up": "y",
//    "num_frames": T, "joint_names": [22], "parents": [22],
//    "contact_joints": [7, 8, 10, 11], "frames": [T][22][3] (rounded to 0.01 mm),
//    "contacts": [T][4]}.
//   <stem> is the output path without a trailing ".npy" or ".json".
//
// Thread safety: pure functions.
#ifndef LODGE_COMMON_MOTION_EXPORT_H_
#define LODGE_COMMON_MOTION_EXPORT_H_

#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/motion/fk.h"
#include "common/motion/motion.h"
#include "common/motion/skeleton.h"

namespace lodge::motion {

enum class ExportFormat { kBvh, kSmplxNpz, kJoints };

// "bvh" | "smplx-npz" | "joints"; InvalidArgument naming the text otherwise.
StatusOr<ExportFormat> ParseExportFormat(const std::string& text);
const char* ExportFormatName(ExportFormat format);
// The usual file extension: ".bvh", ".npz", ".npy".
const char* ExportFormatExtension(ExportFormat format);

// Shape of betas in the npz (SMPL-X default number of shape components).
inline constexpr int kSmplxNumBetas = 10;

Status WriteSmplxNpz(const std::string& path, const Motion& motion);
// Writes <stem>.npy and <stem>.json; returns the two paths written.
StatusOr<std::vector<std::string>> WriteJoints(const std::string& path, const Skeleton& skeleton,
                                               const Motion& motion);
// The JSON text of the joints export (see the file comment).
std::string JointsJson(const FkResult& fk);

// Dispatches on the format; returns the files written.
StatusOr<std::vector<std::string>> ExportMotion(ExportFormat format, const std::string& path,
                                                const Skeleton& skeleton, const Motion& motion);

}  // namespace lodge::motion

#endif  // LODGE_COMMON_MOTION_EXPORT_H_
