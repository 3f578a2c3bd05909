#include "common/motion_export/export.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "common/base/file_util.h"
#include "common/base/npy.h"
#include "common/motion/rotation.h"
#include "common/motion_export/bvh.h"
#include "common/motion_export/npz.h"

namespace lodge::motion {
namespace {

// JSON positions are rounded to this many metres (0.01 mm): plenty for display, 3x smaller.
constexpr double kJsonQuantum = 1e-5;

std::string JointsStem(const std::string& path) {
  for (const char* ext : {".npy", ".json"}) {
    const std::string e(ext);
    if (path.size() > e.size() && path.compare(path.size() - e.size(), e.size(), e) == 0)
      return path.substr(0, path.size() - e.size());
  }
  return path;
}

}  // namespace

StatusOr<ExportFormat> ParseExportFormat(const std::string& text) {
  if (text == "bvh") return ExportFormat::kBvh;
  if (text == "smplx-npz") return ExportFormat::kSmplxNpz;
  if (text == "joints") return ExportFormat::kJoints;
  return InvalidArgumentError("--format: unknown export format '" + text +
                              "' (expected bvh, smplx-npz or joints)");
}

const char* ExportFormatName(ExportFormat format) {
  switch (format) {
    case ExportFormat::kBvh:
      return "bvh";
    case ExportFormat::kSmplxNpz:
      return "smplx-npz";
    case ExportFormat::kJoints:
      return "joints";
  }
  return "?";
}

const char* ExportFormatExtension(ExportFormat format) {
  switch (format) {
    case ExportFormat::kBvh:
      return ".bvh";
    case ExportFormat::kSmplxNpz:
      return ".npz";
    case ExportFormat::kJoints:
      return ".npy";
  }
  return "";
}

StatusOr<UpAxis> ParseUpAxis(const std::string& text) {
  if (text == "y") return UpAxis::kY;
  if (text == "z") return UpAxis::kZ;
  return InvalidArgumentError("--up " + text + ": expected y or z");
}

const char* UpAxisName(UpAxis up) { return up == UpAxis::kY ? "y" : "z"; }

Status WriteSmplxNpz(const std::string& path, const Skeleton& skeleton, const Motion& motion,
                     const ExportOptions& options) {
  const int64_t T = motion.frames;
  const bool z_up = options.up == UpAxis::kZ;
  std::vector<float> transl(T * 3), global_orient(T * 3), body_pose(T * 63);
  std::vector<float> poses(T * kAmassPoseDims, 0.0f);
  for (int64_t t = 0; t < T; ++t) {
    const float* root = motion.root(t);
    if (z_up) {
      // Rx(+90): (x, y, z) -> (x, -z, y), about the rest pelvis J_0 (see export.h).
      const float* j0 = skeleton.rest.data();
      const float p[3] = {j0[0] + root[0], j0[1] + root[1], j0[2] + root[2]};
      const float q[3] = {p[0], -p[2], p[1]};
      for (int c = 0; c < 3; ++c) transl[3 * t + c] = q[c] - j0[c];
      float R[9], Rz[9], quat[4];
      Rot6dToMatrix(motion.rot6d(t, 0), R);
      for (int c = 0; c < 3; ++c) {
        Rz[c] = R[c];           // row 0 stays
        Rz[3 + c] = -R[6 + c];  // row 1 = -row 2
        Rz[6 + c] = R[3 + c];   // row 2 = row 1
      }
      MatrixToQuaternion(Rz, quat);
      QuaternionToAxisAngle(quat, &global_orient[3 * t]);
    } else {
      for (int c = 0; c < 3; ++c) transl[3 * t + c] = root[c];
      Rot6dToAxisAngle(motion.rot6d(t, 0), &global_orient[3 * t]);
    }
    for (int j = 1; j < kNumBodyJoints; ++j)
      Rot6dToAxisAngle(motion.rot6d(t, j), &body_pose[63 * t + 3 * (j - 1)]);
    float* pose = &poses[kAmassPoseDims * t];
    std::copy_n(&global_orient[3 * t], 3, pose);
    std::copy_n(&body_pose[63 * t], 63, pose + 3);
  }
  const std::vector<float> betas(kSmplxNumBetas, 0.0f);
  const double fps = kMotionFps;
  std::vector<std::pair<std::string, std::vector<uint8_t>>> members;
  const auto add = [&members](const std::string& name, const NpyArray& a) {
    members.emplace_back(name, SerializeNpy(a));
  };
  add("transl", MakeNpyFloat32({T, 3}, transl.data()));
  add("global_orient", MakeNpyFloat32({T, 3}, global_orient.data()));
  add("body_pose", MakeNpyFloat32({T, 63}, body_pose.data()));
  add("betas", MakeNpyFloat32({1, kSmplxNumBetas}, betas.data()));
  members.emplace_back("gender", SerializeNpyUnicodeScalar("neutral"));
  members.emplace_back("surface_model_type", SerializeNpyUnicodeScalar("smplx"));
  add("mocap_framerate", MakeNpyFloat64({}, &fps));
  add("poses", MakeNpyFloat32({T, kAmassPoseDims}, poses.data()));
  add("trans", MakeNpyFloat32({T, 3}, transl.data()));
  add("mocap_frame_rate", MakeNpyFloat64({}, &fps));
  return WriteNpzSerialized(path, members);
}

std::string JointsJson(const FkResult& fk) {
  nlohmann::json j;
  j["format"] = "lodge-joints";
  j["version"] = 1;
  j["fps"] = kMotionFps;
  j["units"] = "m";
  j["up"] = "y";
  j["num_frames"] = fk.frames;
  auto& names = j["joint_names"] = nlohmann::json::array();
  for (auto n : BodyJointNames()) names.push_back(std::string(n));
  j["parents"] = BodyParents();
  j["contact_joints"] = std::vector<int>(std::begin(kContactJoints), std::end(kContactJoints));
  auto& frames = j["frames"] = nlohmann::json::array();
  auto& contacts = j["contacts"] = nlohmann::json::array();
  for (int64_t t = 0; t < fk.frames; ++t) {
    nlohmann::json f = nlohmann::json::array();
    for (int k = 0; k < kNumBodyJoints; ++k) {
      nlohmann::json p = nlohmann::json::array();
      for (int c = 0; c < 3; ++c)
        p.push_back(std::round(fk.joints[(t * kNumBodyJoints + k) * 3 + c] / kJsonQuantum) *
                    kJsonQuantum);
      f.push_back(std::move(p));
    }
    frames.push_back(std::move(f));
    nlohmann::json c = nlohmann::json::array();
    for (int k = 0; k < kContactDims; ++k) c.push_back(fk.contacts[t * kContactDims + k]);
    contacts.push_back(std::move(c));
  }
  return j.dump();
}

StatusOr<std::vector<std::string>> WriteJoints(const std::string& path, const Skeleton& skeleton,
                                               const Motion& motion) {
  const FkResult fk = ForwardKinematics(skeleton, motion);
  const std::string stem = JointsStem(path);
  const std::string npy = stem + ".npy", json = stem + ".json";
  LODGE_RETURN_IF_ERROR(
      WriteNpy(npy, MakeNpyFloat32({fk.frames, kNumBodyJoints, 3}, fk.joints.data())));
  LODGE_RETURN_IF_ERROR(WriteFileAtomically(json, JointsJson(fk)));
  return std::vector<std::string>{npy, json};
}

StatusOr<std::vector<std::string>> ExportMotion(ExportFormat format, const std::string& path,
                                                const Skeleton& skeleton, const Motion& motion,
                                                const ExportOptions& options) {
  switch (format) {
    case ExportFormat::kBvh:
      LODGE_RETURN_IF_ERROR(WriteBvh(path, skeleton, motion));
      return std::vector<std::string>{path};
    case ExportFormat::kSmplxNpz:
      LODGE_RETURN_IF_ERROR(WriteSmplxNpz(path, skeleton, motion, options));
      return std::vector<std::string>{path};
    case ExportFormat::kJoints:
      return WriteJoints(path, skeleton, motion);
  }
  return InternalError("unknown export format");
}

}  // namespace lodge::motion
