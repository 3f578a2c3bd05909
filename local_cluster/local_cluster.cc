#include "local_cluster/local_cluster.h"

#include <algorithm>
#include <cstdio>
#include <memory>

#include "common/transport/client.h"
#include "common/transport/clock.h"
#include "coordinator/coordinator.h"
#include "worker/worker.h"

namespace lodge::local_cluster {

StatusOr<std::vector<uint8_t>> RunInProcess(const coordinator::JobBackend& backend,
                                            const worker::SegmentExecutor& executor,
                                            const v1::JobSpec& spec,
                                            const LocalClusterOptions& options) {
  if (options.workers < 1 || options.capacity < 1) {
    return InvalidArgumentError("in-process cluster needs workers >= 1 and capacity >= 1");
  }
  if (options.output_dir.empty())
    return InvalidArgumentError("in-process cluster needs an output directory");
  char prefix[64];
  std::snprintf(prefix, sizeof prefix, "inproc://lodge-local-%p", static_cast<const void*>(&spec));
  transport::SystemClock clock;
  zmq::context_t context;
  coordinator::CoordinatorOptions copt;
  copt.worker_endpoint = std::string(prefix) + "-workers";
  copt.client_endpoint = std::string(prefix) + "-clients";
  copt.store_path = ":memory:";
  copt.heartbeat_interval = options.heartbeat_interval;
  copt.scheduler.segment_deadline = options.segment_deadline;
  copt.scheduler.output_dir = options.output_dir;
  coordinator::Coordinator coordinator(context, &backend, &clock, copt);
  LODGE_RETURN_IF_ERROR(coordinator.Start());
  std::vector<std::unique_ptr<worker::Worker>> workers;
  for (int i = 0; i < options.workers; ++i) {
    worker::WorkerOptions wopt;
    wopt.coordinator_endpoint = coordinator.worker_endpoint();
    wopt.capacity = options.capacity;
    wopt.threads = options.threads;
    wopt.heartbeat_interval = options.heartbeat_interval;
    wopt.name = "local-" + std::to_string(i);
    workers.push_back(std::make_unique<worker::Worker>(context, &executor, &clock, wopt));
    LODGE_RETURN_IF_ERROR(workers.back()->Start());
  }
  transport::ClientOptions client_opt;
  client_opt.endpoint = coordinator.client_endpoint();
  LODGE_ASSIGN_OR_RETURN(auto client, transport::CoordinatorClient::Connect(context, client_opt));
  v1::ClientRequest submit;
  *submit.mutable_submit()->mutable_spec() = spec;
  LODGE_ASSIGN_OR_RETURN(v1::ClientReply submitted, client->Call(submit));
  const std::string job = submitted.submit().job_id();
  v1::JobInfo info;
  info.set_windows_done(-1);
  while (info.state() != v1::JOB_SUCCEEDED && info.state() != v1::JOB_FAILED &&
         info.state() != v1::JOB_CANCELLED) {
    v1::ClientRequest watch;
    watch.mutable_status()->set_job_id(job);
    int64_t wait_ms = client_opt.timeout_ms / 2;
    if (options.progress_interval.count() > 0)
      wait_ms = std::min<int64_t>(wait_ms, options.progress_interval.count());
    watch.mutable_status()->set_wait_ms(static_cast<uint32_t>(wait_ms));
    watch.mutable_status()->set_known_state(info.state());
    watch.mutable_status()->set_known_windows_done(info.windows_done());
    LODGE_ASSIGN_OR_RETURN(v1::ClientReply reply, client->Call(watch));
    const bool changed = reply.status().job().state() != info.state() ||
                         reply.status().job().windows_done() != info.windows_done();
    info = reply.status().job();
    if ((changed || options.progress_interval.count() > 0) && options.on_progress)
      options.on_progress(info);
  }
  if (info.state() != v1::JOB_SUCCEEDED) {
    for (auto& w : workers) w->Stop();
    const StatusCode code = info.error().code() == v1::OK
                                ? StatusCode::kUnknown
                                : static_cast<StatusCode>(info.error().code());
    if (info.error().message().empty()) {
      return Status(code, "in-process job " + job + " " + v1::JobState_Name(info.state()));
    }
    return Status(code, info.error().message());
  }
  v1::ClientRequest fetch;
  fetch.mutable_fetch()->set_job_id(job);
  LODGE_ASSIGN_OR_RETURN(v1::ClientReply fetched, client->Call(fetch));
  const std::string& bytes = fetched.fetch().motion_npy();
  if (options.record_json != nullptr) *options.record_json = fetched.fetch().record_json();
  for (auto& w : workers) w->Stop();
  return std::vector<uint8_t>(bytes.begin(), bytes.end());
}

}  // namespace lodge::local_cluster
