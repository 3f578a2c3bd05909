// Worker: the lodge.v1 worker (proto/README.md, "Worker protocol"; Paranoid Pirate).
//
// Threads: one socket thread owns the DEALER to the coordinator and an inproc PULL; k compute
// threads (k = capacity) each own an inproc PUSH to that PULL and run SegmentExecutor::Run, so
// heartbeats keep flowing while a long segment computes. The socket thread sends READY
// (protocol version, model hash, capacity, threads, capabilities), then a HEARTBEAT whenever it has
// sent nothing for an interval; each interval with nothing from the coordinator costs one liveness
// point, and at zero (or on DISCONNECT) it closes the socket, waits the backoff (doubling from
// reconnect_initial to reconnect_max, reset by any message from the coordinator) and reconnects
// with a fresh socket and READY. Global tasks (proto/README.md §5.7) share the compute threads
// and every rule of segments (capacity, cancel, hand-back) when the executor runs them. Results of
// segments received on an earlier connection are dropped (the coordinator has requeued them).
// Stop() hands back the in-flight segments in a DISCONNECT, cancels them on the compute threads and
// ends.
//
// Lifetime: Start() spawns the threads; Stop() (any thread, e.g. a signal thread) ends them;
// Wait() joins; the destructor stops and joins. The context, executor and clock must outlive it.
#ifndef LODGE_WORKER_WORKER_H_
#define LODGE_WORKER_WORKER_H_

#include <atomic>
#include <chrono>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include "common/base/status.h"
#include "common/base/work_queue.h"
#include "common/transport/clock.h"
#include "common/transport/curve.h"
#include "common/transport/protocol.h"
#include "worker/segment_executor.h"

namespace lodge::worker {

struct WorkerOptions {
  std::string coordinator_endpoint;  // e.g. tcp://coordinator:5555
  int capacity = 1;                  // k: segments at once (one compute thread each)
  int threads = 1;                   // threads per segment (passed to the executor)
  std::chrono::milliseconds heartbeat_interval{transport::kDefaultHeartbeatMs};
  int liveness = transport::kDefaultLiveness;
  std::chrono::milliseconds reconnect_initial{transport::kDefaultReconnectInitialMs};
  std::chrono::milliseconds reconnect_max{transport::kDefaultReconnectMaxMs};
  size_t max_message_bytes = transport::kDefaultMaxMessageBytes;
  std::string name;  // shown by `lodge workers`; default host:pid
  // Advertise the "global-task" capability when the executor runs global windows (false:
  // segments only, like a worker older than global tasks; proto/README.md §5.7).
  bool global_tasks = true;
  std::string server_public_key;  // CURVE: the coordinator's public key (Z85); empty = off
  std::optional<transport::CurveKeyPair> client_keys;
};

class Worker {
 public:
  Worker(zmq::context_t& context, const SegmentExecutor* executor, const transport::Clock* clock,
         WorkerOptions options);
  ~Worker();
  Worker(const Worker&) = delete;
  Worker& operator=(const Worker&) = delete;

  Status Start();
  void Stop();
  Status Wait();
  int segments_done() const { return segments_done_.load(); }

 private:
  struct Task {
    v1::SegmentTask task;
    std::optional<v1::GlobalTask> global;  // set: a global task (`task` unused)
    uint64_t generation;                   // connection the task came on
    std::shared_ptr<std::atomic<bool>> cancelled;
  };
  class Connection;  // the socket thread's connection state and steps (worker.cc)
  void SocketLoop();
  void ComputeLoop();

  zmq::context_t& context_;
  const SegmentExecutor* executor_;
  const transport::Clock* clock_;
  WorkerOptions options_;
  const std::string results_endpoint_;
  std::atomic<bool> stop_{false};
  std::atomic<int> segments_done_{0};
  WorkQueue<Task> queue_;  // closed by Wait(), after the socket thread ended
  std::thread socket_thread_;
  std::vector<std::thread> compute_threads_;
  Status run_status_;
};

}  // namespace lodge::worker

#endif  // LODGE_WORKER_WORKER_H_
