// The skeleton flags of the commands that export or render a motion (`lodge export`, `lodge
// render`, `lodge get --export/--video`): --skeleton (a rest-joints .npy, e.g. the user's
// smplx_neu_J_1.npy), else --model (the bundle's skeleton.rest_joints), else the documented
// default skeleton (common/motion/skeleton.h), with a warning. Also the --export list parser
// shared by `lodge generate` and `lodge get`.
#ifndef LODGE_CLI_SKELETON_FLAGS_H_
#define LODGE_CLI_SKELETON_FLAGS_H_

#include <CLI/CLI.hpp>

#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/motion/export.h"
#include "common/motion/skeleton.h"

namespace lodge::cli {

struct SkeletonFlags {
  std::string skeleton_path;
  std::string model_path;
};

// Adds --skeleton and --model (the bundle) to `cmd`.
void AddSkeletonFlags(CLI::App* cmd, SkeletonFlags* f);

// The skeleton the flags name; errors name --skeleton / --model.
StatusOr<motion::Skeleton> ResolveSkeleton(const SkeletonFlags& f);

// "bvh", "smplx-npz", "joints" (each entry one name) -> formats; InvalidArgument naming --export.
StatusOr<std::vector<motion::ExportFormat>> ParseExportList(const std::vector<std::string>& names);

}  // namespace lodge::cli

#endif  // LODGE_CLI_SKELETON_FLAGS_H_
