// The files of a job whose windows are all done, written off the server thread (on the
// BackgroundPool): the window results stitched by JobBackend::Stitch into <dir>/<stem>.npy
// (written atomically), then JobBackend::WriteOutputs (the spec's exports, video and sidecar).
//
// Thread safety: a pure function of its request and the (immutable) backend; any thread.
#ifndef LODGE_COORDINATOR_FINISH_JOB_H_
#define LODGE_COORDINATOR_FINISH_JOB_H_

#include <string>
#include <vector>

#include "common/base/status.h"
#include "coordinator/job_backend.h"
#include "lodge/v1/client.pb.h"
#include "lodge/v1/segment.pb.h"

namespace lodge::coordinator {

// FinishRequest: job_backend.h.

// The .npy path on success. Errors carry the context "stitching" or "job outputs" and name the
// path they could not write; the job's partial files are removed then (the window results stay
// in the store, so `lodge retry` writes them again once the cause is fixed).
StatusOr<std::string> WriteFinishedJob(const JobBackend& backend, const FinishRequest& request);

}  // namespace lodge::coordinator

#endif  // LODGE_COORDINATOR_FINISH_JOB_H_
