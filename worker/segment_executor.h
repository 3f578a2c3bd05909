// SegmentExecutor: how a worker samples one segment, as a seam. The product executor
// (pipeline_executor.h) converts the task into lodge::pipeline::SegmentJob and calls
// RunSegment, the same function `lodge generate` uses; tests use a deterministic fake.
//
// Thread safety: implementations are immutable after construction and Run() is called from
// the worker's k compute threads at once. `cancelled` turns true when the coordinator abandons
// the segment or the worker shuts down; an implementation may stop early (returning
// Cancelled) or ignore it.
#ifndef LODGE_WORKER_SEGMENT_EXECUTOR_H_
#define LODGE_WORKER_SEGMENT_EXECUTOR_H_

#include <atomic>
#include <string>

#include "common/base/status.h"
#include "lodge/v1/global.pb.h"
#include "lodge/v1/segment.pb.h"

namespace lodge::worker {

class SegmentExecutor {
 public:
  virtual ~SegmentExecutor() = default;
  // Bundle::model_hash() of the worker's model (sent in READY).
  virtual const std::string& model_hash() const = 0;
  // The canonical numerics fingerprint of the executor's arithmetic (sent in READY;
  // common/pipeline/numerics.h). Default: "" (the coordinator's "unknown").
  virtual std::string numerics() const { return {}; }
  // The (frames, nfeats) unnormalized window of `task`, using up to `threads` threads.
  virtual StatusOr<v1::Tensor> Run(const v1::SegmentTask& task, int threads,
                                   const std::atomic<bool>& cancelled) const = 0;
  // Whether RunGlobal is implemented: the worker then lists the "global-task" capability in
  // READY (proto/README.md §5.7). Default: no (segments only, as older workers).
  virtual bool runs_global() const { return false; }
  // The (rows, nfeats) unnormalized sample of a global window, using up to `threads` threads.
  virtual StatusOr<v1::Tensor> RunGlobal(const v1::GlobalTask& task, int threads,
                                         const std::atomic<bool>& cancelled) const {
    (void)task, (void)threads, (void)cancelled;
    return UnimplementedError("this worker does not run global tasks");
  }
};

}  // namespace lodge::worker

#endif  // LODGE_WORKER_SEGMENT_EXECUTOR_H_
