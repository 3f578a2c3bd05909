// Motion exporters: BVH (bvh.h), SMPL-X parameters (.npz) and joint positions (.npy + .json),
// behind one entry point used by `lodge export` and the job-outputs helper (job_outputs.h).
//
// smplx-npz: one file that `smplx` (SMPL-X body model package), AMASS loaders and the SMPL-X
// Blender add-on read as it is (docs/exports.md has the recipes):
//   smplx keys, fed straight to smplx.create(path, model_type='smplx', num_betas=10,
//   batch_size=T)(**{k: torch.from_numpy(v) for k in these}) (SMPLX.forward broadcasts betas):
//   transl          (T, 3)   float32  root translation d[4:7], metres (SMPL-X adds it to the
//                                     posed pelvis J_0(betas), exactly like LODGE's FK)
//   global_orient   (T, 3)   float32  axis-angle of joint 0 (ax_from_6v, rotation.h)
//   body_pose       (T, 63)  float32  axis-angle of joints 1..21
//   betas           (1, 10)  float32  zeros (LODGE uses the neutral shape, zero betas)
//   gender          ()       <U7      'neutral'
//   surface_model_type ()    <U5      'smplx'
//   mocap_framerate ()       float64  30
//   AMASS keys (the same motion):
//   poses           (T, 165) float32  global_orient | body_pose | jaw, eyes 9 | hands 90 (zeros)
//   trans           (T, 3)   float32  = transl
//   mocap_frame_rate ()      float64  30
//   Up axis (ExportOptions::up): y (LODGE's and SMPL-X's own frame) or z (AMASS): z-up is the
//   whole body turned by Rx(+90 deg), (x, y, z) -> (x, -z, y): global_orient' = Rx R_0 and,
//   since SMPL-X rotates about the rest pelvis J_0, transl' = Rx (J_0 + transl) - J_0.
// joints: (T, 22, 3) float32 world joint positions (fk.h), metres, y up, as <stem>.npy and a
//   JSON for web viewers, <stem>.json:
//   {"format": "lodge-joints", "version": 1, "fps": 30, "units": "m", "up": "y",
//    "num_frames": T, "joint_names": [22], "parents": [22],
//    "contact_joints": [7, 8, 10, 11], "frames": [T][22][3] (rounded to 0.01 mm),
//    "contacts": [T][4]}.
//   <stem> is the output path without a trailing ".npy" or ".json".
//
// Thread safety: pure functions.
#ifndef LODGE_COMMON_MOTION_EXPORT_EXPORT_H_
#define LODGE_COMMON_MOTION_EXPORT_EXPORT_H_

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
// AMASS SMPL-X `poses` width: 55 joints x 3 (root, 21 body, jaw, 2 eyes, 2 x 15 hand joints).
inline constexpr int kAmassPoseDims = 165;

enum class UpAxis { kY, kZ };
// "y" | "z"; InvalidArgument naming --up otherwise.
StatusOr<UpAxis> ParseUpAxis(const std::string& text);
const char* UpAxisName(UpAxis up);

struct ExportOptions {
  UpAxis up = UpAxis::kY;  // smplx-npz only; BVH and joints are always y up
};

// `skeleton` gives J_0 for the z-up translation.
Status WriteSmplxNpz(const std::string& path, const Skeleton& skeleton, const Motion& motion,
                     const ExportOptions& options = {});
// Writes <stem>.npy and <stem>.json; returns the two paths written.
StatusOr<std::vector<std::string>> WriteJoints(const std::string& path, const Skeleton& skeleton,
                                               const Motion& motion);
// The JSON text of the joints export (see the file comment).
std::string JointsJson(const FkResult& fk);

// Dispatches on the format; returns the files written.
StatusOr<std::vector<std::string>> ExportMotion(ExportFormat format, const std::string& path,
                                                const Skeleton& skeleton, const Motion& motion,
                                                const ExportOptions& options = {});

}  // namespace lodge::motion

#endif  // LODGE_COMMON_MOTION_EXPORT_EXPORT_H_
