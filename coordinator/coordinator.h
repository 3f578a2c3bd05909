// Coordinator: the lodge.v1 broker (proto/README.md). One server thread owns every socket of
// the coordinator: a ROUTER for workers, a ROUTER for clients and an inproc PULL that the
// background pool wakes; it owns the JobStore, the WorkerRegistry and the Scheduler, so none of
// them needs a lock. The global stage and a finished job's stitching and output files (FK,
// exports, video) run on the BackgroundPool, never on the server thread; with CURVE keys a
// ZapHandler thread admits only listed worker and client keys.
//
// Per loop: poll (timeout <= heartbeat interval / 2) -> read every queued message (bounded per
// turn) -> run the pools' completions (jobs finished first, then plans in) -> evict workers
// silent for interval * liveness (their segments are requeued; not counted as failures right
// after a stall of the coordinator itself) -> expire segment deadlines -> dispatch pending windows
// -> send cancels and heartbeats -> post finished jobs' outputs to the pool. The store writes of
// the worker messages read in one turn are one transaction, and so are those of the completions,
// evictions, deadlines and dispatches; each is committed before anything that depends on it is
// sent (JobStore::Batch: one fsync per tick, not per result). Every rejected message
// (malformed frames, unknown protocol version, unknown message type, oversize, wrong model
// hash) is logged with its reason and, where a reply is possible, answered with an Error; the
// coordinator keeps serving. No exception escapes the server thread or a pool thread: each is
// caught at the boundary and becomes the failure of the job concerned, or a logged error. The
// global stage runs on one BackgroundPool and finished jobs' outputs on another, so no plan
// (however slow) delays a finished job; a shared features path is read with limits
// (shared_input.h); the store is locked against a second coordinator (store_lock.h).
//
// Lifetime: Start() spawns the server thread and returns once the sockets are bound (endpoints
// readable, `tcp://host:*` resolved) and the store recovered; Stop() (any thread) ends the loop;
// the destructor stops and joins. The context, backend and clock must outlive the coordinator.
#ifndef LODGE_COORDINATOR_COORDINATOR_H_
#define LODGE_COORDINATOR_COORDINATOR_H_

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <zmq.hpp>

#include "common/base/status.h"
#include "common/transport/clock.h"
#include "common/transport/curve.h"
#include "common/transport/protocol.h"
#include "coordinator/job_backend.h"
#include "coordinator/scheduler.h"

namespace lodge::coordinator {

class CoordinatorMetrics;  // coordinator/metrics.h

struct CoordinatorOptions {
  std::string worker_endpoint = "tcp://*:5555";  // bound; workers connect here
  std::string client_endpoint = "tcp://*:5556";  // bound; `lodge` connects here
  std::string store_path = "lodge-jobs.db";      // SQLite job store (":memory:" for tests)
  SchedulerOptions scheduler;
  std::chrono::milliseconds heartbeat_interval{transport::kDefaultHeartbeatMs};
  int liveness = transport::kDefaultLiveness;
  int background_threads = 1;  // songs in the global stage / jobs writing their outputs at once
  size_t max_message_bytes = transport::kDefaultMaxMessageBytes;
  // CURVE: when set, both sockets are CURVE servers and only the listed keys get in.
  std::optional<transport::CurveKeyPair> curve_keys;
  std::set<std::string> allowed_workers;
  std::set<std::string> allowed_clients;
  // When set, the server thread reports to it (coordinator/metrics.h); must outlive the
  // coordinator. The HTTP side is coordinator/metrics_server.h.
  CoordinatorMetrics* metrics = nullptr;
};

class Coordinator {
 public:
  Coordinator(zmq::context_t& context, const JobBackend* backend, const transport::Clock* clock,
              CoordinatorOptions options);
  ~Coordinator();
  Coordinator(const Coordinator&) = delete;
  Coordinator& operator=(const Coordinator&) = delete;

  Status Start();
  void Stop();
  // Blocks until the server thread ends; returns why it ended (OK after Stop()).
  Status Wait();

  // Resolved endpoints (after Start()).
  const std::string& worker_endpoint() const { return bound_worker_endpoint_; }
  const std::string& client_endpoint() const { return bound_client_endpoint_; }

 private:
  class Server;  // the server thread's state (coordinator_server.cc)

  zmq::context_t& context_;
  const JobBackend* backend_;
  const transport::Clock* clock_;
  const CoordinatorOptions options_;
  const std::string control_endpoint_;
  std::string bound_worker_endpoint_, bound_client_endpoint_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::mutex mu_;
  std::condition_variable cv_;
  bool started_ = false;  // guarded by mu_
  Status start_status_;   // guarded by mu_
  Status run_status_;     // written by the server thread before it ends
};

}  // namespace lodge::coordinator

#endif  // LODGE_COORDINATOR_COORDINATOR_H_
