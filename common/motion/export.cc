#include "common/motion/export.h"

#include <cmath>

#include <nlohmann/json.hpp>

#include "common/base/file_util.h"
#include "common/base/npy.h"
#include "common/motion/bvh.h"
#include "common/motion/npz.h"
#include "common/motion/rotation.h"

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
    case ExportFormat::kBvh: return "bvh";
    case ExportFormat::kSmplxNpz: return "smplx-npz";
    case ExportFormat::kJoints: return "joints";
  }
  return "?";
}

const char* ExportFormatExtension(ExportFormat format) {
  switch (format) {
    case ExportFormat::kBvh: return ".bvh";
    case ExportFormat::kSmplxNpz: return ".npz";
    case ExportFormat::kJoints: return ".npy";
  }
  return "";
}

Status WriteSmplxNpz(const std::string& path, const Motion& motion) {
  const int64_t T = motion.frames;
  std::vector<float> transl(T * 3), global_orient(T * 3), body_pose(T * 63);
  for (int64_t t = 0; t < T; ++t) {
    for (int c = 0; c < 3; ++c) transl[3 * t + c] = motion.root(t)[c];
    Rot6dToAxisAngle(motion.rot6d(t, 0), &global_orient[3 * t]);
    for (int j = 1; j < kNumBodyJoints; ++j) Rot6dToAxisAngle(motion.rot6d(t, j), &body_pose[63 * t + 3 * (j - 1)]);
  }
  const std::vector<float> betas(kSmplxNumBetas, 0.0f);
  const double fps = kMotionFps;
  std::vector<std::pair<std::string, NpyArray>> members;
  members.emplace_back("transl", MakeNpyFloat32({T, 3}, transl.data()));
  members.emplace_back("global_orient", MakeNpyFloat32({T, 3}, global_orient.data()));
  members.emplace_back("body_pose", MakeNpyFloat32({T, 63}, body_pose.data()));
  members.emplace_back("betas", MakeNpyFloat32({kSmplxNumBetas}, betas.data()));
  members.emplace_back("mocap_framerate", MakeNpyFloat64({}, &fps));
  return WriteNpz(path, members);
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
        p.push_back(std::round(fk.joints[(t * kNumBodyJoints + k) * 3 + c] / kJsonQuantum) * kJsonQuantum);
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
  LODGE_RETURN_IF_ERROR(WriteNpy(npy, MakeNpyFloat32({fk.frames, kNumBodyJoints, 3}, fk.joints.data())));
  LODGE_RETURN_IF_ERROR(WriteFileAtomically(json, JointsJson(fk)));
  return std::vector<std::string>{npy, json};
}

StatusOr<std::vector<std::string>> ExportMotion(ExportFormat format, const std::string& path,
                                                const Skeleton& skeleton, const Motion& motion) {
  switch (format) {
    case ExportFormat::kBvh:
      LODGE_RETURN_IF_ERROR(WriteBvh(path, skeleton, motion));
      return std::vector<std::string>{path};
    case ExportFormat::kSmplxNpz:
      LODGE_RETURN_IF_ERROR(WriteSmplxNpz(path, motion));
      return std::vector<std::string>{path};
    case ExportFormat::kJoints:
      return WriteJoints(path, skeleton, motion);
  }
  return InternalError("unknown export format");
}

}  // namespace lodge::motion
