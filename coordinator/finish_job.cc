#include "coordinator/finish_job.h"

#include "common/base/file_util.h"

namespace lodge::coordinator {

StatusOr<std::string> WriteFinishedJob(const JobBackend& backend, const FinishRequest& request) {
  auto bytes = backend.Stitch(request.plan, request.windows);
  if (!bytes.ok()) return bytes.status().WithContext("stitching");
  const std::string path = request.dir + "/" + request.stem + ".npy";
  Status st = MakeDirectories(request.dir);
  if (st.ok()) st = WriteFileAtomically(path, bytes->data(), bytes->size());
  if (!st.ok()) return st.WithContext("stitching");
  st = backend.WriteOutputs(request.spec, request.dir, request.stem, *bytes,
                            request.window_numerics);
  if (!st.ok()) return st.WithContext("job outputs");
  return path;
}

}  // namespace lodge::coordinator
