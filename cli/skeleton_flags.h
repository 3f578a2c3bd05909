// The skeleton flags of the commands that export or render a motion (`lodge export`, `lodge
// render`, `lodge get --export/--video`): --skeleton (a rest-joints .npy, e.g. the user's
// smplx_neu_J_1.npy), else --model (the bundle's skeleton.rest_joints), else the documented
// default skeleton (common/motion/skeleton.h), with a warning. -m is short for --model everywhere.
// Also the --export list parser shared by `lodge generate` and `lodge get`.
#ifndef LODGE_CLI_SKELETON_FLAGS_H_
#define LODGE_CLI_SKELETON_FLAGS_H_

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/bundle/bundle.h"
#include "common/motion/motion.h"
#include "common/motion/skeleton.h"
#include "common/motion_export/export.h"
#include "common/pipeline/job_record.h"

namespace lodge::cli {

struct SkeletonFlags {
  std::string skeleton_path;
  std::string model_path;
};

// Adds --skeleton and -m/--model (the bundle) to `cmd`, in the Model help group.
void AddSkeletonFlags(CLI::App* cmd, SkeletonFlags* f);

// The skeleton the flags name; errors name --skeleton / --model.
StatusOr<motion::Skeleton> ResolveSkeleton(const SkeletonFlags& f);
// The skeleton.rest_joints of an open bundle (`path` names it), else the default skeleton with
// one warning. For a command that has the bundle open already (opening it again would repeat
// the bundle's own warnings).
StatusOr<motion::Skeleton> SkeletonOfBundle(const bundle::Bundle& b, const std::string& path);

// "bvh", "smplx-npz", "joints" (each entry one name) -> formats; InvalidArgument naming --export.
StatusOr<std::vector<motion::ExportFormat>> ParseExportList(const std::vector<std::string>& names);

// The CLI11 check of an export format name (bvh | smplx-npz | joints), listed in the help.
CLI::Validator ExportFormatValidator();

// Adds --up y|z (the up axis of the smplx-npz export) to `cmd`.
void AddUpAxisFlag(CLI::App* cmd, std::string* up);

// The job record's "outputs" section (common/pipeline/job_record.h) for these --export,
// --up and --video values: what `lodge generate` and `lodge get` write next to the motion.
pipeline::JobRecordOutputs RecordOutputsOf(const std::vector<std::string>& exports,
                                           const std::string& up, bool video);

// Logs motion::MotionWarnings (all-zero motion, degenerate 6D, absurd root) as warnings.
void WarnAboutMotion(const motion::Motion& m, const std::string& what);

}  // namespace lodge::cli

#endif  // LODGE_CLI_SKELETON_FLAGS_H_
