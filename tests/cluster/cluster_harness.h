// In-process cluster for tests: a Coordinator and K Workers in one process, sharing one
// zmq::context_t, talking over tcp://127.0.0.1:* (resolved from last_endpoint) exactly as
// separate processes would; fake backend and executor (tests/cluster/fake_pipeline.h). Waits
// use the coordinator's `status --wait` watch and ZeroMQ pollers with deadlines, never sleeps.
#ifndef LODGE_TESTS_CLUSTER_CLUSTER_HARNESS_H_
#define LODGE_TESTS_CLUSTER_CLUSTER_HARNESS_H_

#include <memory>
#include <string>
#include <vector>

#include "common/transport/client.h"
#include "coordinator/coordinator.h"
#include "tests/cluster/fake_pipeline.h"
#include "worker/worker.h"

namespace lodge::testing {

inline constexpr char kFakeHash[] = "fake:model-a";

struct HarnessOptions {
  // Eviction after liveness x heartbeat_ms = 1 s of silence: a loaded 2-core machine can stall a
  // thread for a few hundred ms, which must not evict a live worker.
  int heartbeat_ms = 250;
  int liveness = 4;
  int max_attempts = 3;
  int segment_deadline_ms = 20000;
  std::string store_path;  // default: <scratch>/jobs.db
};

class InProcessCluster {
 public:
  explicit InProcessCluster(HarnessOptions options = {});
  ~InProcessCluster();

  Status StartCoordinator(coordinator::CoordinatorOptions* tweak = nullptr);
  // Stops the coordinator (clean shutdown) and starts a new one on the same endpoints and store.
  Status RestartCoordinator();
  // Adds a worker with its own FakeExecutor (configure it through the returned pointer before
  // the worker gets work: hooks are read on compute threads).
  FakeExecutor* AddWorker(const std::string& model_hash = kFakeHash, int capacity = 1,
                          transport::CurveKeyPair* keys = nullptr,
                          const std::string& server_key = "");
  Status StartWorkers();
  void StopWorker(size_t i);

  std::unique_ptr<transport::CoordinatorClient> Client(const std::string& server_key = "",
                                                       transport::CurveKeyPair* keys = nullptr,
                                                       int timeout_ms = 5000);
  // Waits (watch) until the job is terminal; returns its final info.
  StatusOr<v1::JobInfo> WaitTerminal(transport::CoordinatorClient& client, const std::string& job,
                                     int timeout_ms = 20000);

  zmq::context_t& context() { return context_; }
  FakeBackend& backend() { return backend_; }  // configure before StartCoordinator
  coordinator::Coordinator& coordinator() { return *coordinator_; }
  const std::string& scratch() const { return scratch_; }
  const HarnessOptions& options() const { return options_; }

 private:
  HarnessOptions options_;
  std::string scratch_;
  zmq::context_t context_;
  transport::SystemClock clock_;
  FakeBackend backend_{kFakeHash};
  std::unique_ptr<coordinator::Coordinator> coordinator_;
  std::string worker_endpoint_ = "tcp://127.0.0.1:*", client_endpoint_ = "tcp://127.0.0.1:*";
  struct WorkerSlot {
    std::unique_ptr<FakeExecutor> executor;
    worker::WorkerOptions options;
    std::unique_ptr<worker::Worker> worker;
  };
  std::vector<WorkerSlot> workers_;
};

}  // namespace lodge::testing

#endif  // LODGE_TESTS_CLUSTER_CLUSTER_HARNESS_H_
