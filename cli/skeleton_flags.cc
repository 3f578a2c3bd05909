#include "cli/skeleton_flags.h"

#include "cli/flag_conventions.h"
#include "common/base/logging.h"
#include "common/bundle/bundle.h"
#include "common/motion/motion_checks.h"

namespace lodge::cli {

void AddSkeletonFlags(CLI::App* cmd, SkeletonFlags* f) {
  cmd->add_option("--skeleton", f->skeleton_path,
                  "rest joints .npy, shape (55,3)/(52,3)/(22,3), metres (e.g. smplx_neu_J_1.npy); "
                  "default: the --model bundle's, else the built-in SMPL-X neutral skeleton")
      ->group(kGroupModel);
  cmd->add_option("-m,--model", f->model_path, "model bundle whose skeleton.rest_joints to use")
      ->group(kGroupModel);
}

StatusOr<motion::Skeleton> SkeletonOfBundle(const bundle::Bundle& b, const std::string& path) {
  const std::string name(motion::kRestJointsTensor);
  if (b.Has(name)) {
    LODGE_ASSIGN_OR_RETURN(bundle::ConstTensor t, b.Tensor(name, {motion::kNumSmplxJoints, 3}));
    return motion::SkeletonFromRestJoints(t.data, t.shape, path + ":" + name);
  }
  GetLogger("cli")->warn("--model {}: the bundle has no {}; using the {}", path, name,
                         motion::DefaultSkeleton().source);
  return motion::DefaultSkeleton();
}

StatusOr<motion::Skeleton> ResolveSkeleton(const SkeletonFlags& f) {
  if (!f.skeleton_path.empty()) {
    auto s = motion::SkeletonFromNpy(f.skeleton_path);
    if (!s.ok()) return s.status().WithContext("--skeleton");
    return s;
  }
  if (!f.model_path.empty()) {
    auto b = bundle::Bundle::Open(f.model_path);
    if (!b.ok()) return b.status().WithContext("--model");
    return SkeletonOfBundle(**b, f.model_path);
  }
  GetLogger("cli")->warn("no --skeleton or --model: using the {}",
                         motion::DefaultSkeleton().source);
  return motion::DefaultSkeleton();
}

StatusOr<std::vector<motion::ExportFormat>> ParseExportList(const std::vector<std::string>& names) {
  std::vector<motion::ExportFormat> out;
  for (const std::string& n : names) {
    StatusOr<motion::ExportFormat> format = motion::ParseExportFormat(n);
    if (!format.ok()) {
      return InvalidArgumentError("--export: unknown export format '" + n +
                                  "' (expected bvh, smplx-npz or joints)");
    }
    out.push_back(*format);
  }
  return out;
}

CLI::Validator ExportFormatValidator() {
  return CLI::IsMember({motion::ExportFormatName(motion::ExportFormat::kBvh),
                        motion::ExportFormatName(motion::ExportFormat::kSmplxNpz),
                        motion::ExportFormatName(motion::ExportFormat::kJoints)});
}

void AddUpAxisFlag(CLI::App* cmd, std::string* up) {
  cmd->add_option("--up", *up,
                  "up axis of the smplx-npz export (z: AMASS; BVH and joints stay y-up)")
      ->check(CLI::IsMember(
          {motion::UpAxisName(motion::UpAxis::kY), motion::UpAxisName(motion::UpAxis::kZ)}))
      ->capture_default_str()
      ->group(kGroupOutputs);
}

void WarnAboutMotion(const motion::Motion& m, const std::string& what) {
  for (const std::string& w : motion::MotionWarnings(m, what)) GetLogger("cli")->warn("{}", w);
}

pipeline::JobRecordOutputs RecordOutputsOf(const std::vector<std::string>& exports,
                                           const std::string& up, bool video) {
  pipeline::JobRecordOutputs o;
  o.exports = exports;
  o.up = up;
  o.video = video;
  return o;
}

}  // namespace lodge::cli
