#include "tests/cluster/cluster_harness.h"

#include "tests/util/test_util.h"

namespace lodge::testing {

InProcessCluster::InProcessCluster(HarnessOptions options)
    : options_(std::move(options)), scratch_(ScratchDir()) {
  if (options_.store_path.empty()) options_.store_path = scratch_ + "/jobs.db";
}

InProcessCluster::~InProcessCluster() {
  for (auto& w : workers_) {
    if (w.worker) w.worker->Stop();
  }
  workers_.clear();
  coordinator_.reset();
}

Status InProcessCluster::StartCoordinator(coordinator::CoordinatorOptions* tweak) {
  coordinator::CoordinatorOptions opt;
  if (tweak != nullptr) opt = *tweak;
  opt.worker_endpoint = worker_endpoint_;
  opt.client_endpoint = client_endpoint_;
  opt.store_path = options_.store_path;
  opt.heartbeat_interval = std::chrono::milliseconds(options_.heartbeat_ms);
  opt.liveness = options_.liveness;
  opt.scheduler.max_attempts = options_.max_attempts;
  opt.scheduler.segment_deadline = std::chrono::milliseconds(options_.segment_deadline_ms);
  opt.scheduler.output_dir = scratch_ + "/out";
  coordinator_ = std::make_unique<coordinator::Coordinator>(context_, &backend_, &clock_, opt);
  LODGE_RETURN_IF_ERROR(coordinator_->Start());
  worker_endpoint_ = coordinator_->worker_endpoint();
  client_endpoint_ = coordinator_->client_endpoint();
  return OkStatus();
}

Status InProcessCluster::RestartCoordinator() {
  coordinator_->Stop();
  LODGE_RETURN_IF_ERROR(coordinator_->Wait());
  coordinator_.reset();
  return StartCoordinator();
}

FakeExecutor* InProcessCluster::AddWorker(const std::string& model_hash, int capacity,
                                          transport::CurveKeyPair* keys,
                                          const std::string& server_key) {
  WorkerSlot slot;
  slot.executor = std::make_unique<FakeExecutor>(model_hash);
  slot.options.coordinator_endpoint = coordinator_->worker_endpoint();
  slot.options.capacity = capacity;
  slot.options.heartbeat_interval = std::chrono::milliseconds(options_.heartbeat_ms);
  slot.options.liveness = options_.liveness;
  slot.options.reconnect_initial = std::chrono::milliseconds(options_.heartbeat_ms);
  slot.options.reconnect_max = std::chrono::milliseconds(options_.heartbeat_ms * 4);
  slot.options.name = Numbered("w", static_cast<int64_t>(workers_.size()));
  if (keys != nullptr) {
    slot.options.client_keys = *keys;
    slot.options.server_public_key = server_key;
  }
  workers_.push_back(std::move(slot));
  return workers_.back().executor.get();
}

Status InProcessCluster::StartWorkers() {
  for (auto& w : workers_) {
    if (w.worker) continue;
    w.worker = std::make_unique<worker::Worker>(context_, w.executor.get(), &clock_, w.options);
    LODGE_RETURN_IF_ERROR(w.worker->Start());
  }
  return OkStatus();
}

void InProcessCluster::StopWorker(size_t i) {
  workers_[i].worker->Stop();
  (void)workers_[i].worker->Wait();
}

std::unique_ptr<transport::CoordinatorClient> InProcessCluster::Client(
    const std::string& server_key, transport::CurveKeyPair* keys, int timeout_ms) {
  transport::ClientOptions opt;
  opt.endpoint = coordinator_->client_endpoint();
  opt.timeout_ms = timeout_ms;
  opt.server_public_key = server_key;
  if (keys != nullptr) opt.client_keys = *keys;
  auto c = transport::CoordinatorClient::Connect(context_, opt);
  return c.ok() ? *std::move(c) : nullptr;
}

StatusOr<v1::JobInfo> InProcessCluster::WaitTerminal(transport::CoordinatorClient& client,
                                                     const std::string& job, int timeout_ms) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  v1::JobInfo info;
  info.set_state(v1::JOB_STATE_UNSPECIFIED);
  info.set_windows_done(-1);
  while (std::chrono::steady_clock::now() < deadline) {
    v1::ClientRequest req;
    req.mutable_status()->set_job_id(job);
    req.mutable_status()->set_wait_ms(1000);
    req.mutable_status()->set_known_state(info.state());
    req.mutable_status()->set_known_windows_done(info.windows_done());
    LODGE_ASSIGN_OR_RETURN(v1::ClientReply reply, client.Call(req));
    info = reply.status().job();
    if (info.state() == v1::JOB_SUCCEEDED || info.state() == v1::JOB_FAILED ||
        info.state() == v1::JOB_CANCELLED) {
      return info;
    }
  }
  return DeadlineExceededError("job " + job + " not terminal within " + std::to_string(timeout_ms) +
                               " ms");
}

}  // namespace lodge::testing
