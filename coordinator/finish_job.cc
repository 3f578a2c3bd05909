#include "coordinator/finish_job.h"

#include <filesystem>

#include "common/base/file_util.h"

namespace lodge::coordinator {

namespace {

// After a failed write: the job's own files in its directory (<stem>.*, <stem>_*, and temp
// files) go, so no partial output is left for a reader; the directory itself stays if it was
// not ours, and anything else in it is not touched.
void RemovePartialOutputs(const FinishRequest& request) {
  std::error_code ec;
  if (!std::filesystem::is_directory(request.dir, ec)) return;
  for (const auto& e : std::filesystem::directory_iterator(request.dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(request.stem + ".", 0) == 0 || name.rfind(request.stem + "_", 0) == 0) {
      std::filesystem::remove_all(e.path(), ec);
    }
  }
}

}  // namespace

StatusOr<std::string> WriteFinishedJob(const JobBackend& backend, const FinishRequest& request) {
  auto bytes = backend.Stitch(request.plan, request.windows);
  if (!bytes.ok()) return bytes.status().WithContext("stitching");
  const std::string path = request.dir + "/" + request.stem + ".npy";
  Status st = MakeDirectories(request.dir);
  if (st.ok()) st = WriteFileAtomically(path, bytes->data(), bytes->size());
  if (!st.ok()) {
    RemovePartialOutputs(request);
    return st.WithContext("stitching");
  }
  st = backend.WriteOutputs(request, *bytes);
  if (!st.ok()) {
    RemovePartialOutputs(request);
    return st.WithContext("job outputs");
  }
  return path;
}

}  // namespace lodge::coordinator
