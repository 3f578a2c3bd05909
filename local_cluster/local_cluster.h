// RunInProcess: one job through the cluster code in a single process (one machine, no
// daemons): a Coordinator and K Workers sharing one zmq::context_t, talking over inproc://
// (no network, no ports), a throwaway in-memory job store, the same scheduler, heartbeats,
// retries and stitching as `lodge-coordinator` + `lodge-worker`. `lodge generate` runs every
// song through it (cli/generate_command.cc); with the pipeline backend/executor the output is
// byte-identical to pipeline::Generate with the same options (tests/cluster). The job store is
// SQLite ":memory:" (nothing on disk); the stitched .npy is also written to
// <output_dir>/<job>/<song>.npy, which the caller owns (generate uses a temp dir it removes).
// A failed job returns its error (code and message, as the coordinator recorded them).
//
// Thread safety: re-entrant (each call has its own context and endpoints).
#ifndef LODGE_LOCAL_CLUSTER_LOCAL_CLUSTER_H_
#define LODGE_LOCAL_CLUSTER_LOCAL_CLUSTER_H_

#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "common/base/status.h"
#include "coordinator/job_backend.h"
#include "worker/segment_executor.h"

namespace lodge::local_cluster {

struct LocalClusterOptions {
  int workers = 1;         // K in-process workers
  int capacity = 1;        // segments per worker at once
  int threads = 1;         // intra-op threads per segment (lodge-worker --threads)
  std::string output_dir;  // required: <output_dir>/<job>/<song>.npy is written
  std::chrono::milliseconds heartbeat_interval{1000};
  std::chrono::milliseconds segment_deadline{std::chrono::minutes(30)};
  // Called on the calling thread with the job's info whenever its state or windows_done
  // changes (the coordinator's status watch), last with the terminal state; with
  // progress_interval > 0 also at least that often (for a live display of step counters).
  std::function<void(const v1::JobInfo&)> on_progress;
  std::chrono::milliseconds progress_interval{0};
  // When set: receives the job record the coordinator wrote (FetchReply.record_json; "" if the
  // backend writes none).
  std::string* record_json = nullptr;
};

// Returns the stitched (T, 139) .npy bytes (also written under output_dir).
StatusOr<std::vector<uint8_t>> RunInProcess(const coordinator::JobBackend& backend,
                                            const worker::SegmentExecutor& executor,
                                            const v1::JobSpec& spec,
                                            const LocalClusterOptions& options);

}  // namespace lodge::local_cluster

#endif  // LODGE_LOCAL_CLUSTER_LOCAL_CLUSTER_H_
