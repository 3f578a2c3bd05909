#include "coordinator/coordinator.h"

#include <algorithm>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <new>
#include <utility>
#include <vector>

#include "common/base/file_util.h"
#include "common/base/logging.h"
#include "common/pipeline/numerics.h"
#include "common/transport/envelope.h"
#include "common/transport/handshake_monitor.h"
#include "common/transport/status_convert.h"
#include "coordinator/background_pool.h"
#include "coordinator/finish_job.h"
#include "coordinator/job_store.h"
#include "coordinator/list_page.h"
#include "coordinator/metrics.h"
#include "coordinator/shared_input.h"
#include "coordinator/store_lock.h"
#include "coordinator/worker_registry.h"
#include "lodge/v1/worker.pb.h"

namespace lodge::coordinator {
namespace {

constexpr int kMaxCapacity = 1024;           // sanity bound on a worker's READY capacity
constexpr size_t kMaxRecordBytes = 1 << 20;  // a job record is a few kB (docs/job-record.md)
constexpr size_t kMaxWatches = 4096;         // parked `status --wait` requests, all clients
// One client (routing id) parks at most this many; a further one answers its oldest at once,
// so a client can only exhaust its own watches (`lodge wait` parks one at a time).
constexpr size_t kMaxWatchesPerClient = 16;
// A watch is answered within this at the latest, whatever wait_ms asked for.
constexpr uint32_t kMaxWatchMs = 60000;
constexpr int kMaxMessagesPerTurn = 256;  // per socket per loop turn
// Rejection logging per peer: 5 lines a minute, reasons cut to 200 characters, at most 10000
// peers remembered (then forgotten at once).
constexpr int kRejectionLogsPerWindow = 5;
constexpr std::chrono::seconds kRejectionLogWindow{60};
constexpr size_t kMaxLoggedReasonChars = 200;
constexpr size_t kMaxRateLimitedPeers = 10000;

// What an exception on a thread boundary means as a Status (nothing escapes a thread).
Status FromException(const std::string& what) {
  try {
    throw;
  } catch (const std::bad_alloc&) {
    return ResourceExhaustedError(what + ": out of memory");
  } catch (const std::exception& e) {
    return InternalError(what + ": " + e.what());
  } catch (...) {
    return InternalError(what + ": unknown exception");
  }
}

std::string UniqueInproc(const void* self, const char* what) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "inproc://lodge-coordinator-%p-%s", self, what);
  return buf;
}

}  // namespace

// Everything the server thread owns.
class Coordinator::Server {
 public:
  Server(Coordinator* owner)
      : owner_(owner),
        log_(GetLogger("coordinator")),
        workers_(owner->context_, zmq::socket_type::router),
        clients_(owner->context_, zmq::socket_type::router),
        control_(owner->context_, zmq::socket_type::pull),
        registry_(owner->clock_, owner->options_.heartbeat_interval, owner->options_.liveness) {}

  ~Server() {
    // Before the sockets they monitor.
    worker_monitor_.reset();
    client_monitor_.reset();
  }

  Status Setup();
  Status Loop();

 private:
  const CoordinatorOptions& opt() const { return owner_->options_; }
  Status ConfigureRouter(zmq::socket_t& s, std::string_view zap_domain, const std::string& endpoint,
                         std::string* bound);
  // Each handles one message; false when there was none.
  bool HandleWorkerMessage();
  bool HandleClientMessage();
  // peer_address: Envelope::peer_address of the message ("" unknown).
  void HandleWorkerEnvelope(const std::string& id, const std::string& body,
                            const std::string& peer_address = "");
  void HandleClientEnvelope(const std::string& id, const std::string& body);
  void HandleReady(const std::string& id, const v1::Ready& ready, const std::string& peer_address);
  void RejectWorker(const std::string& id, const Status& why, bool disconnect);
  // Rejections are logged at most kRejectionLogsPerWindow per peer per window (then counted,
  // and the count logged): junk from one peer cannot flood the log.
  bool MayLogRejection(const std::string& peer);
  struct RejectionLog {
    transport::Clock::TimePoint window_start{};
    int logged = 0;
    int suppressed = 0;
  };
  std::map<std::string, RejectionLog> rejection_log_;
  // Handshake failures of the ROUTERs (CURVE: a non-CURVE peer, a wrong server key, a ZAP
  // refusal), logged as rejections (proto/README.md §8).
  std::unique_ptr<transport::HandshakeMonitor> worker_monitor_, client_monitor_;
  void LogHandshakeFailures(transport::HandshakeMonitor& monitor, const char* side);
  void SendToWorker(const std::string& id, const v1::CoordinatorToWorker& msg);
  // Sends the reply (`st` not OK: the error instead), or, while the client messages of a tick
  // are read, queues it until that tick's store writes are committed (FlushReplies).
  void ReplyClient(const std::string& id, v1::ClientReply& reply, const Status& st);
  void SendReply(const std::string& id, v1::ClientReply& reply);
  void FlushReplies();
  bool defer_replies_ = false;
  // Plans of a client batch's submits and retries: posted once the batch is committed, so a
  // global stage that kills the process finds its job and its counted attempt in the store.
  std::vector<std::pair<std::string, v1::JobSpec>> deferred_plans_;
  void PostDeferredPlans();
  std::vector<std::pair<std::string, v1::ClientReply>> deferred_replies_;
  // Long work off the server thread: a song's global stage on plan_pool_; the outputs of jobs
  // whose windows are all done on finish_pool_, so that no plan (however slow, or stuck on a
  // path) delays a finished job.
  // With --global-stage workers: PlanGlobal off the thread, the windows then go to workers.
  void PostPlan(const std::string& job_id, v1::JobSpec spec);
  // Jobs whose global windows are all done: PlanFromGlobal off the thread, then OnPlanned.
  void PostGlobalBuilds();
  // The stage a job runs off the server thread; it may count its steps into the progress.
  template <typename T>
  using OffThreadStage = std::function<StatusOr<T>(const v1::JobSpec&, PlanProgress*)>;
  // Runs `stage` on plan_pool_ (counted as a plan attempt, skipped once cancelled), `done`
  // with its outcome on the server thread. The job's status shows the stage's progress
  // meanwhile; its first stage's start is stored (Scheduler::PlanStarted).
  template <typename T>
  void PostOffThread(const std::string& job_id, v1::JobSpec spec, OffThreadStage<T> stage,
                     std::function<void(StatusOr<T>)> done);
  // Runs on plan_pool_: reads a shared features path (shared_input.h), then `stage`.
  template <typename T>
  StatusOr<T> PlanOffThread(const std::string& job_id, v1::JobSpec spec,
                            const std::atomic<bool>& cancelled, PlanProgress* progress,
                            const OffThreadStage<T>& stage) const;
  void PostFinishes();
  // Evictions only when may_evict (every queued worker message has been read), deadlines, and
  // the windows to dispatch (store writes only: the caller commits, then SendWork sends).
  std::vector<Dispatch> Housekeeping(bool may_evict);
  // Sends the dispatches, then the scheduler's cancels and the heartbeats due.
  void SendWork(std::vector<Dispatch> dispatches);
  // Commits one loop tick's store writes (JobStore::Batch); a failure is logged (job_store.h).
  void CommitTick(JobStore::Batch& batch);
  void AnswerWatches(bool all);

  struct Watch {
    std::string client;
    uint64_t request_id;
    v1::StatusRequest request;
    transport::Clock::TimePoint deadline;
  };
  std::vector<Watch> watches_;
  void AnswerWatch(const Watch& w);
  // The coordinator's own stalls (the loop did not turn for over a heartbeat interval: SIGSTOP,
  // swapping): when the last one ended, and when the loop last turned.
  transport::Clock::TimePoint last_stall_end_{}, last_turn_{};

  Coordinator* owner_;
  std::shared_ptr<spdlog::logger> log_;
  zmq::socket_t workers_, clients_, control_;
  std::unique_ptr<transport::ZapHandler> zap_;
  std::unique_ptr<StoreLock> store_lock_;  // held while the store is open (store_lock.h)
  std::unique_ptr<JobStore> store_;
  WorkerRegistry registry_;
  std::unique_ptr<Scheduler> scheduler_;
  std::unique_ptr<BackgroundPool> plan_pool_, finish_pool_;
  // QUEUED jobs whose global stage is posted: set on cancel, so the stage is skipped.
  std::map<std::string, std::shared_ptr<std::atomic<bool>>> plan_cancelled_;
  // Jobs whose global stage is posted: its progress (erased when planned).
  std::map<std::string, std::shared_ptr<PlanProgress>> plan_progress_;
  // scheduler_->Info / List plus what only the server knows: the global stage's progress.
  StatusOr<v1::JobInfo> JobInfoOf(const std::string& job_id, int capacity) const;
  void AddServerFields(v1::JobInfo* info) const;
  std::unique_ptr<MetricsHook> metrics_hook_;  // when opt().metrics is set
};

Status Coordinator::Server::ConfigureRouter(zmq::socket_t& s, std::string_view zap_domain,
                                            const std::string& endpoint, std::string* bound) {
  try {
    s.set(zmq::sockopt::linger, 0);
    s.set(zmq::sockopt::router_mandatory, 1);
    s.set(zmq::sockopt::maxmsgsize,
          static_cast<int64_t>(opt().max_message_bytes) + transport::kZmqMaxMsgSlackBytes);
    if (opt().curve_keys) {
      LODGE_RETURN_IF_ERROR(transport::ConfigureCurveServer(s, *opt().curve_keys, zap_domain));
    }
    s.bind(endpoint);
    *bound = s.get(zmq::sockopt::last_endpoint);
  } catch (const zmq::error_t& e) {
    return UnavailableError("cannot bind " + endpoint + ": " + e.what());
  }
  return OkStatus();
}

Status Coordinator::Server::Setup() {
  if (opt().curve_keys) {
    zap_ = std::make_unique<transport::ZapHandler>(owner_->context_, opt().allowed_workers,
                                                   opt().allowed_clients);
    LODGE_RETURN_IF_ERROR(zap_->Start());
  }
  if (opt().store_path != ":memory:") {
    LODGE_ASSIGN_OR_RETURN(store_lock_, StoreLock::Acquire(opt().store_path));
  }
  LODGE_ASSIGN_OR_RETURN(store_, JobStore::Open(opt().store_path));
  LODGE_RETURN_IF_ERROR(MakeDirectories(opt().scheduler.output_dir));
  scheduler_ =
      std::make_unique<Scheduler>(store_.get(), owner_->backend_, owner_->clock_, opt().scheduler);
  LODGE_ASSIGN_OR_RETURN(std::vector<std::string> to_plan, scheduler_->Recover());
  try {
    control_.set(zmq::sockopt::linger, 0);
    control_.bind(owner_->control_endpoint_);
  } catch (const zmq::error_t& e) {
    return InternalError("bind " + owner_->control_endpoint_ + ": " + e.what());
  }
  LODGE_RETURN_IF_ERROR(ConfigureRouter(workers_, transport::kZapDomainWorkers,
                                        opt().worker_endpoint, &owner_->bound_worker_endpoint_));
  LODGE_RETURN_IF_ERROR(ConfigureRouter(clients_, transport::kZapDomainClients,
                                        opt().client_endpoint, &owner_->bound_client_endpoint_));
  if (opt().metrics) metrics_hook_ = std::make_unique<MetricsHook>(opt().metrics, owner_->clock_);
  if (opt().curve_keys) {
    LODGE_ASSIGN_OR_RETURN(worker_monitor_, transport::HandshakeMonitor::Attach(
                                                owner_->context_, workers_, "workers"));
    LODGE_ASSIGN_OR_RETURN(client_monitor_, transport::HandshakeMonitor::Attach(
                                                owner_->context_, clients_, "clients"));
  }
  plan_pool_ = std::make_unique<BackgroundPool>(owner_->context_, opt().background_threads,
                                                owner_->control_endpoint_);
  finish_pool_ = std::make_unique<BackgroundPool>(owner_->context_, opt().background_threads,
                                                  owner_->control_endpoint_);
  for (const std::string& id : to_plan) {
    auto spec = scheduler_->SpecOf(id);
    if (spec.ok())
      PostPlan(id, *std::move(spec));
    else
      scheduler_->OnPlanned(id, spec.status());
  }
  log_->info("serving workers on {} and clients on {} (model {}, store {}{})",
             owner_->bound_worker_endpoint_, owner_->bound_client_endpoint_,
             owner_->backend_->model_hash().substr(0, 12), opt().store_path,
             opt().curve_keys ? ", CURVE" : "");
  return OkStatus();
}

void Coordinator::Server::CommitTick(JobStore::Batch& batch) {
  Status st = batch.Commit();
  if (!st.ok()) log_->error("job store: one loop tick's writes were lost: {}", st.ToString());
  scheduler_->OnStoreCommit(st);
}

void Coordinator::Server::SendToWorker(const std::string& id, const v1::CoordinatorToWorker& msg) {
  Status st = transport::SendEnvelope(workers_, &id, msg, opt().max_message_bytes);
  if (!st.ok()) log_->warn("send to worker {}: {}", transport::PeerName(id), st.ToString());
  registry_.MarkSent(id);
}

bool Coordinator::Server::MayLogRejection(const std::string& peer) {
  const auto now = owner_->clock_->Now();
  if (rejection_log_.size() > kMaxRateLimitedPeers) rejection_log_.clear();
  RejectionLog& r = rejection_log_[peer];
  if (now - r.window_start >= kRejectionLogWindow) {
    if (r.suppressed > 0) {
      log_->warn("{} more rejected messages from peer {} were not logged", r.suppressed, peer);
    }
    r = RejectionLog{now, 0, 0};
  }
  if (r.logged < kRejectionLogsPerWindow) {
    ++r.logged;
    return true;
  }
  ++r.suppressed;
  return false;
}

void Coordinator::Server::RejectWorker(const std::string& id, const Status& why, bool disconnect) {
  const std::string peer = transport::PeerName(id);
  if (MayLogRejection(peer)) {
    log_->warn("rejected message from worker peer {}: {}", peer,
               transport::Printable(why.ToString(), kMaxLoggedReasonChars));
  }
  v1::CoordinatorToWorker msg;
  transport::StatusToProto(why, msg.mutable_error());
  (void)transport::SendEnvelope(workers_, &id, msg, opt().max_message_bytes);
  if (disconnect) {
    v1::CoordinatorToWorker bye;
    bye.mutable_disconnect()->set_reason(why.message());
    (void)transport::SendEnvelope(workers_, &id, bye, opt().max_message_bytes);
  }
}

void Coordinator::Server::LogHandshakeFailures(transport::HandshakeMonitor& monitor,
                                               const char* side) {
  for (const transport::HandshakeFailure& f : monitor.Drain()) {
    // libzmq names the local endpoint, not the peer: the budget is per endpoint and kind.
    if (MayLogRejection(f.endpoint + " " + f.what))
      log_->warn("rejected {} connection on {}: {}", side, f.endpoint, f.what);
  }
}

void Coordinator::Server::HandleReady(const std::string& id, const v1::Ready& ready,
                                      const std::string& peer_address) {
  if (ready.protocol_version() != transport::kProtocolVersion) {
    return RejectWorker(
        id,
        UnimplementedError("worker " + ready.name() + " speaks protocol version " +
                           std::to_string(ready.protocol_version()) + ", this coordinator " +
                           std::to_string(transport::kProtocolVersion)),
        true);
  }
  if (ready.model_hash() != owner_->backend_->model_hash()) {
    return RejectWorker(
        id,
        FailedPreconditionError("worker " + ready.name() + " has model " + ready.model_hash() +
                                ", the coordinator " + owner_->backend_->model_hash()),
        true);
  }
  if (ready.capacity() < 1 || ready.capacity() > kMaxCapacity || ready.threads() < 1) {
    return RejectWorker(id,
                        InvalidArgumentError("worker " + ready.name() + " READY has capacity " +
                                             std::to_string(ready.capacity()) + ", threads " +
                                             std::to_string(ready.threads())),
                        true);
  }
  if (registry_.Find(id) != nullptr) {
    // A second READY on the same connection: its earlier segments are gone.
    scheduler_->OnWorkerLost(id, "lost", "worker " + ready.name() + " re-registered");
  }
  WorkerEntry entry;
  entry.identity = id;
  entry.name = ready.name().empty() ? transport::PeerName(id) : transport::Printable(ready.name());
  entry.model_hash = ready.model_hash();
  entry.capacity = ready.capacity();
  entry.threads = ready.threads();
  entry.numerics = ready.numerics();
  entry.address = transport::Printable(peer_address);
  entry.global_tasks = std::find(ready.capabilities().begin(), ready.capabilities().end(),
                                 transport::kCapabilityGlobalTask) != ready.capabilities().end();
  log_->info("worker {} ready: capacity {}, {} threads, numerics {} ({})", entry.name,
             entry.capacity, entry.threads, pipeline::NumericsFingerprint(entry.numerics),
             entry.numerics.empty() ? "none reported" : entry.numerics);
  registry_.Add(std::move(entry));
  v1::CoordinatorToWorker hb;
  hb.mutable_heartbeat();
  SendToWorker(id, hb);
}

bool Coordinator::Server::HandleWorkerMessage() {
  std::string id;
  auto env =
      transport::ReceiveEnvelope(workers_, /*from_router=*/true, opt().max_message_bytes, &id);
  if (!env.ok()) {
    if (env.status().code() == StatusCode::kUnavailable) return false;  // nothing there
    registry_.Touch(id);
    RejectWorker(id, env.status(), env.status().code() == StatusCode::kUnimplemented);
    return true;
  }
  HandleWorkerEnvelope(id, env->body, env->peer_address);
  return true;
}

void Coordinator::Server::HandleWorkerEnvelope(const std::string& id, const std::string& body,
                                               const std::string& peer_address) {
  v1::WorkerToCoordinator msg;
  Status st = transport::ParseEnvelopeBody(body, &msg, "worker peer " + transport::PeerName(id));
  if (!st.ok()) return RejectWorker(id, st, false);
  if (msg.kind_case() == v1::WorkerToCoordinator::KIND_NOT_SET) {
    return RejectWorker(id, UnimplementedError("unknown worker message type"), false);
  }
  if (msg.has_ready()) return HandleReady(id, msg.ready(), peer_address);
  WorkerEntry* worker = registry_.Find(id);
  if (worker == nullptr) {
    if (msg.has_disconnect()) return;
    // Paranoid Pirate: an unknown peer (e.g. after a coordinator restart) must reconnect and
    // send READY again.
    log_->info("message from unregistered worker peer {}: asking it to reconnect",
               transport::PeerName(id));
    v1::CoordinatorToWorker bye;
    bye.mutable_disconnect()->set_reason("not registered: reconnect and send READY");
    (void)transport::SendEnvelope(workers_, &id, bye, opt().max_message_bytes);
    return;
  }
  registry_.Touch(id);
  switch (msg.kind_case()) {
    case v1::WorkerToCoordinator::kHeartbeat:
      break;
    case v1::WorkerToCoordinator::kResult:
    case v1::WorkerToCoordinator::kGlobalResult: {
      const bool global = msg.has_global_result();
      Status honest = global ? scheduler_->OnGlobalResult(id, registry_, msg.global_result())
                             : scheduler_->OnResult(id, registry_, msg.result());
      if (honest.ok()) {
        if (metrics_hook_ && !global) metrics_hook_->OnResult(msg.result());
      } else {
        // A worker that lies about its work gets no more: disconnected, its windows requeued.
        const std::string name = worker->name;
        log_->error("disconnecting worker {}: {}", name, honest.ToString());
        RejectWorker(id, honest, /*disconnect=*/true);
        registry_.Remove(id);
        scheduler_->OnWorkerLost(id, "lost",
                                 "worker " + name + " disconnected: " + honest.message());
      }
      break;
    }
    case v1::WorkerToCoordinator::kDisconnect: {
      const std::string name = worker->name;
      log_->info("worker {} disconnected: {} ({} segments handed back)", name,
                 msg.disconnect().reason(), msg.disconnect().handed_back_size());
      registry_.Remove(id);
      scheduler_->OnWorkerLost(id, "handed_back", "worker " + name + " shut down");
      break;
    }
    default:
      break;
  }
}

void Coordinator::Server::ReplyClient(const std::string& id, v1::ClientReply& reply,
                                      const Status& st) {
  if (!st.ok()) {
    reply.clear_kind();
    transport::StatusToProto(st, reply.mutable_error());
  }
  if (defer_replies_) {
    deferred_replies_.emplace_back(id, std::move(reply));
    return;
  }
  SendReply(id, reply);
}

void Coordinator::Server::FlushReplies() {
  for (auto& [id, reply] : std::exchange(deferred_replies_, {})) SendReply(id, reply);
}

void Coordinator::Server::SendReply(const std::string& id, v1::ClientReply& reply) {
  Status sent = transport::SendEnvelope(clients_, &id, reply, opt().max_message_bytes);
  if (sent.code() == StatusCode::kResourceExhausted) {
    // E.g. the motion of a very long song in a Fetch: answer with the reason instead.
    reply.clear_kind();
    transport::StatusToProto(sent.WithContext("reply"), reply.mutable_error());
    sent = transport::SendEnvelope(clients_, &id, reply, opt().max_message_bytes);
  }
  if (!sent.ok()) log_->warn("reply to client {}: {}", transport::PeerName(id), sent.ToString());
}

bool Coordinator::Server::HandleClientMessage() {
  std::string id;
  auto env =
      transport::ReceiveEnvelope(clients_, /*from_router=*/true, opt().max_message_bytes, &id);
  if (!env.ok()) {
    if (env.status().code() == StatusCode::kUnavailable) return false;
    if (MayLogRejection(transport::PeerName(id))) {
      log_->warn("rejected message from client peer {}: {}", transport::PeerName(id),
                 transport::Printable(env.status().ToString(), kMaxLoggedReasonChars));
    }
    v1::ClientReply reply;
    ReplyClient(id, reply, env.status());
    return true;
  }
  HandleClientEnvelope(id, env->body);
  return true;
}

void Coordinator::Server::HandleClientEnvelope(const std::string& id, const std::string& body) {
  v1::ClientReply reply;
  v1::ClientRequest req;
  Status st = transport::ParseEnvelopeBody(body, &req, "client peer " + transport::PeerName(id));
  if (st.ok() && req.kind_case() == v1::ClientRequest::KIND_NOT_SET) {
    st = UnimplementedError("unknown client request type");
  }
  reply.set_request_id(req.request_id());
  if (!st.ok()) {
    if (MayLogRejection(transport::PeerName(id))) {
      log_->warn("rejected message from client peer {}: {}", transport::PeerName(id),
                 transport::Printable(st.ToString(), kMaxLoggedReasonChars));
    }
    return ReplyClient(id, reply, st);
  }
  const int capacity = registry_.TotalCapacity();
  switch (req.kind_case()) {
    case v1::ClientRequest::kSubmit: {
      const v1::JobSpec& spec = req.submit().spec();
      if (!spec.features_path().empty()) {
        // Cheap (open O_NONBLOCK + fstat): a FIFO, device or oversized file is refused now.
        Status shared =
            CheckSharedFile(spec.features_path(), opt().max_message_bytes, "job features_path");
        if (!shared.ok()) return ReplyClient(id, reply, shared);
      }
      // Refused now with the reason, rather than queued to fail later.
      Status valid = owner_->backend_->ValidateSpec(spec);
      if (!valid.ok()) return ReplyClient(id, reply, valid.WithContext("submit"));
      auto job_id = scheduler_->Submit(spec);
      if (!job_id.ok()) return ReplyClient(id, reply, job_id.status());
      PostPlan(*job_id, req.submit().spec());
      reply.mutable_submit()->set_job_id(*job_id);
      break;
    }
    case v1::ClientRequest::kStatus: {
      auto info = JobInfoOf(req.status().job_id(), capacity);
      if (!info.ok()) return ReplyClient(id, reply, info.status());
      const auto& sr = req.status();
      if (sr.wait_ms() > 0 && info->state() == sr.known_state() &&
          info->windows_done() == sr.known_windows_done() && info->state() != v1::JOB_SUCCEEDED &&
          info->state() != v1::JOB_FAILED && info->state() != v1::JOB_CANCELLED) {
        size_t mine = 0;
        auto oldest = watches_.end();
        for (auto it = watches_.begin(); it != watches_.end(); ++it) {
          if (it->client != id) continue;
          if (mine++ == 0) oldest = it;
        }
        if (mine >= kMaxWatchesPerClient) {
          AnswerWatch(*oldest);
          watches_.erase(oldest);
        }
        if (watches_.size() < kMaxWatches) {
          const uint32_t wait_ms = std::min(sr.wait_ms(), kMaxWatchMs);
          watches_.push_back({id, req.request_id(), sr,
                              owner_->clock_->Now() + std::chrono::milliseconds(wait_ms)});
          return;
        }
      }
      *reply.mutable_status()->mutable_job() = *info;
      break;
    }
    case v1::ClientRequest::kList: {
      Status listed = FillListPage(
          *scheduler_, capacity, req.list(), opt().max_message_bytes,
          [this](v1::JobInfo* info) { AddServerFields(info); }, reply.mutable_list());
      if (!listed.ok()) return ReplyClient(id, reply, listed);
      break;
    }
    case v1::ClientRequest::kCancel: {
      auto info = scheduler_->Cancel(req.cancel().job_id(), registry_);
      if (!info.ok()) return ReplyClient(id, reply, info.status());
      if (auto it = plan_cancelled_.find(req.cancel().job_id()); it != plan_cancelled_.end()) {
        *it->second = true;  // its global stage, if not started yet, is skipped
      }
      log_->info("job {} cancelled by a client", req.cancel().job_id());
      *reply.mutable_cancel()->mutable_job() = *info;
      break;
    }
    case v1::ClientRequest::kFetch: {
      auto info = JobInfoOf(req.fetch().job_id(), capacity);
      if (!info.ok()) return ReplyClient(id, reply, info.status());
      auto path = scheduler_->OutputPath(req.fetch().job_id());
      if (!path.ok()) return ReplyClient(id, reply, path.status());
      auto bytes = ReadFileString(*path);
      if (!bytes.ok()) return ReplyClient(id, reply, bytes.status());
      if (bytes->size() > opt().max_message_bytes) {
        return ReplyClient(
            id, reply,
            ResourceExhaustedError("output " + *path + " (" + std::to_string(bytes->size()) +
                                   " bytes) is over the message limit of " +
                                   std::to_string(opt().max_message_bytes) +
                                   " bytes (--max-message-mb); read it where the "
                                   "coordinator runs"));
      }
      *reply.mutable_fetch()->mutable_job() = *info;
      reply.mutable_fetch()->set_motion_npy(*std::move(bytes));
      // The job record next to it (<song>.json), if the backend wrote one.
      const std::string record = std::filesystem::path(*path).replace_extension(".json").string();
      std::error_code ec;
      if (std::filesystem::is_regular_file(record, ec) &&
          std::filesystem::file_size(record, ec) <= kMaxRecordBytes) {
        auto text = ReadFileString(record);
        if (text.ok()) reply.mutable_fetch()->set_record_json(*std::move(text));
      }
      break;
    }
    case v1::ClientRequest::kRetry: {
      auto replan = scheduler_->Retry(req.retry().job_id());
      if (!replan.ok()) return ReplyClient(id, reply, replan.status());
      if (*replan) {
        auto spec = scheduler_->SpecOf(req.retry().job_id());
        if (spec.ok())
          PostPlan(req.retry().job_id(), *std::move(spec));
        else
          scheduler_->OnPlanned(req.retry().job_id(), spec.status());
      }
      auto info = JobInfoOf(req.retry().job_id(), capacity);
      if (!info.ok()) return ReplyClient(id, reply, info.status());
      log_->info("job {} retried by a client", req.retry().job_id());
      *reply.mutable_retry()->mutable_job() = *info;
      break;
    }
    case v1::ClientRequest::kDeleteJob: {  // retention (retention.cc)
      Status deleted = scheduler_->Delete(req.delete_job().job_id());
      if (!deleted.ok()) return ReplyClient(id, reply, deleted);
      reply.mutable_delete_job()->set_job_id(req.delete_job().job_id());
      break;
    }
    case v1::ClientRequest::kPrune: {
      const v1::PruneRequest& pr = req.prune();
      auto pruned = scheduler_->Prune(pr.has_older_than_seconds()
                                          ? std::optional<double>(pr.older_than_seconds())
                                          : std::nullopt,
                                      pr.has_keep() ? std::optional<int>(pr.keep()) : std::nullopt);
      if (!pruned.ok()) return ReplyClient(id, reply, pruned.status());
      for (const std::string& j : *pruned) reply.mutable_prune()->add_job_ids(j);
      break;
    }
    case v1::ClientRequest::kWorkers: {
      const auto now = owner_->clock_->Now();
      auto* out = reply.mutable_workers();
      out->set_model_hash(owner_->backend_->model_hash());
      for (const auto& [wid, w] : registry_.workers()) {
        auto* info = out->add_workers();
        info->set_name(w.name);
        info->set_model_hash(w.model_hash);
        info->set_capacity(w.capacity);
        info->set_threads(w.threads);
        info->set_busy(w.busy);
        info->set_segments_done(w.segments_done);
        info->set_last_seen_seconds_ago(std::chrono::duration<double>(now - w.last_seen).count());
        info->set_numerics(w.numerics);
        info->set_address(w.address);
      }
      break;
    }
    default:
      break;
  }
  ReplyClient(id, reply, OkStatus());
}

void Coordinator::Server::AddServerFields(v1::JobInfo* info) const {
  auto it = plan_progress_.find(info->job_id());
  if (it == plan_progress_.end()) return;
  info->set_global_steps_done(it->second->steps_done);
  info->set_global_steps_total(it->second->steps_total);
}

StatusOr<v1::JobInfo> Coordinator::Server::JobInfoOf(const std::string& job_id,
                                                     int capacity) const {
  LODGE_ASSIGN_OR_RETURN(v1::JobInfo info, scheduler_->Info(job_id, capacity));
  AddServerFields(&info);
  return info;
}

template <typename T>
StatusOr<T> Coordinator::Server::PlanOffThread(const std::string& job_id, v1::JobSpec spec,
                                               const std::atomic<bool>& cancelled,
                                               PlanProgress* progress,
                                               const OffThreadStage<T>& stage) const {
  if (cancelled) return CancelledError("job " + job_id + " was cancelled before its global stage");
  try {
    if (!spec.features_path().empty()) {
      LODGE_ASSIGN_OR_RETURN(std::string bytes,
                             ReadSharedFile(spec.features_path(), opt().max_message_bytes,
                                            "features of job " + job_id));
      spec.clear_features_path();
      spec.set_features_npy(std::move(bytes));
    }
    return stage(spec, progress);
  } catch (...) {
    return FromException("global stage of job " + job_id);
  }
}

template <typename T>
void Coordinator::Server::PostOffThread(const std::string& job_id, v1::JobSpec spec,
                                        OffThreadStage<T> stage,
                                        std::function<void(StatusOr<T>)> done) {
  // Counted before it starts: a crash during the stage is counted too (max_plan_attempts).
  // The job's first start is stored with it (JobInfo.started_unix, also after a restart); read
  // here, on the server thread (the clock is the server's): the stage starts now unless the
  // plan pool is busy with other songs.
  Status counted = scheduler_->PlanStarted(job_id, owner_->clock_->WallSeconds());
  if (!counted.ok()) log_->error("{}", counted.ToString());
  auto cancelled = std::make_shared<std::atomic<bool>>(false);
  plan_cancelled_[job_id] = cancelled;
  auto progress = std::make_shared<PlanProgress>();
  plan_progress_[job_id] = progress;
  plan_pool_->Post([this, job_id, cancelled, progress, spec = std::move(spec),
                    stage = std::move(stage),
                    done = std::move(done)]() -> BackgroundPool::Completion {
    auto out = std::make_shared<StatusOr<T>>(
        PlanOffThread<T>(job_id, spec, *cancelled, progress.get(), stage));
    return [this, job_id, out, progress, done] {
      plan_cancelled_.erase(job_id);
      plan_progress_.erase(job_id);
      done(std::move(*out));
    };
  });
}

void Coordinator::Server::PostDeferredPlans() {
  auto plans = std::move(deferred_plans_);
  deferred_plans_.clear();
  for (auto& [job_id, spec] : plans) PostPlan(job_id, std::move(spec));
}

void Coordinator::Server::PostPlan(const std::string& job_id, v1::JobSpec spec) {
  if (defer_replies_) {
    deferred_plans_.emplace_back(job_id, std::move(spec));
    return;
  }
  const JobBackend* backend = owner_->backend_;
  if (opt().scheduler.global_on_workers) {
    // Only the plan here; the windows are sampled by workers (proto/README.md §5.7).
    PostOffThread<std::vector<v1::GlobalTask>>(
        job_id, std::move(spec),
        [this, job_id, backend](const v1::JobSpec& s, PlanProgress*) {
          log_->info("job {}: planning its global windows for workers", job_id);
          return backend->PlanGlobal(s);
        },
        [this, job_id](StatusOr<std::vector<v1::GlobalTask>> tasks) {
          scheduler_->OnGlobalPlanned(job_id, std::move(tasks));
        });
    return;
  }
  PostOffThread<PlannedJob>(
      job_id, std::move(spec),
      [this, job_id, backend](const v1::JobSpec& s, PlanProgress* progress) {
        log_->info("job {}: global stage started", job_id);
        const auto t0 = std::chrono::steady_clock::now();
        StatusOr<PlannedJob> planned = backend->PlanWithProgress(s, progress);
        if (opt().metrics) {
          opt().metrics->ObserveGlobalStage(
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        }
        return planned;
      },
      [this, job_id](StatusOr<PlannedJob> planned) {
        scheduler_->OnPlanned(job_id, std::move(planned));
      });
}

void Coordinator::Server::PostGlobalBuilds() {
  const JobBackend* backend = owner_->backend_;
  for (GlobalBuild& b : scheduler_->TakeGlobalBuilds()) {
    auto motions = std::make_shared<const std::vector<v1::Tensor>>(std::move(b.motions));
    PostOffThread<PlannedJob>(
        b.job_id, std::move(b.spec),
        [backend, motions](const v1::JobSpec& s, PlanProgress*) {
          return backend->PlanFromGlobal(s, *motions);
        },
        [this, job_id = b.job_id](StatusOr<PlannedJob> planned) {
          scheduler_->OnPlanned(job_id, std::move(planned));
        });
  }
}

void Coordinator::Server::PostFinishes() {
  for (FinishRequest& request : scheduler_->TakeFinishes()) {
    finish_pool_->Post([this, request = std::move(request)]() -> BackgroundPool::Completion {
      StatusOr<std::string> path = InternalError("unset");
      try {
        path = WriteFinishedJob(*owner_->backend_, request);
      } catch (...) {
        path = FromException("outputs of job " + request.job_id);
      }
      return [this, job_id = request.job_id, path = std::move(path)] {
        scheduler_->OnFinished(job_id, path);
      };
    });
  }
}

void Coordinator::Server::AnswerWatches(bool all) {
  const auto now = owner_->clock_->Now();
  const int capacity = registry_.TotalCapacity();
  std::vector<Watch> keep;
  for (Watch& w : watches_) {
    auto info = JobInfoOf(w.request.job_id(), capacity);
    const bool changed = !info.ok() || info->state() != w.request.known_state() ||
                         info->windows_done() != w.request.known_windows_done();
    if (!all && !changed && now < w.deadline) {
      keep.push_back(std::move(w));
      continue;
    }
    AnswerWatch(w);
  }
  watches_ = std::move(keep);
}

void Coordinator::Server::AnswerWatch(const Watch& w) {
  auto info = JobInfoOf(w.request.job_id(), registry_.TotalCapacity());
  v1::ClientReply reply;
  reply.set_request_id(w.request_id);
  if (info.ok()) *reply.mutable_status()->mutable_job() = *info;
  ReplyClient(w.client, reply, info.ok() ? OkStatus() : info.status());
}

std::vector<Dispatch> Coordinator::Server::Housekeeping(bool may_evict) {
  for (const std::string& id : may_evict ? registry_.Expired() : std::vector<std::string>{}) {
    const WorkerEntry* w = registry_.Find(id);
    const std::string name = w->name;
    const auto silent_ms = opt().heartbeat_interval.count() * opt().liveness;
    // Within one liveness period (+ an interval) of the coordinator's own stall, a worker's
    // silence may be ours (it heard no heartbeat during the stall and reconnected on a new
    // socket), so its windows are requeued without counting a failure (proto/README.md §5.5).
    const bool our_stall =
        last_stall_end_ != transport::Clock::TimePoint{} &&
        owner_->clock_->Now() - last_stall_end_ <= (opt().liveness + 1) * opt().heartbeat_interval;
    log_->warn("evicting worker {}: no message for over {} ms{}", name, silent_ms,
               our_stall ? " (since the coordinator stalled)" : "");
    registry_.Remove(id);
    scheduler_->OnWorkerLost(id, our_stall ? "interrupted" : "lost",
                             "worker " + name + " evicted after " + std::to_string(silent_ms) +
                                 " ms of silence" +
                                 (our_stall ? " following a coordinator stall" : ""));
  }
  scheduler_->ExpireDeadlines();
  return scheduler_->AssignWork(registry_);
}

void Coordinator::Server::SendWork(std::vector<Dispatch> dispatches) {
  for (Dispatch& d : dispatches) {
    v1::CoordinatorToWorker msg;
    if (d.global) {
      *msg.mutable_global() = std::move(*d.global);
    } else {
      if (metrics_hook_) metrics_hook_->OnDispatch(d.task);
      *msg.mutable_segment() = std::move(d.task);
    }
    SendToWorker(d.worker_identity, msg);
  }
  for (auto& [id, ref] : scheduler_->TakeCancels()) {
    if (registry_.Find(id) == nullptr) continue;
    v1::CoordinatorToWorker msg;
    *msg.mutable_cancel()->mutable_segment() = ref;
    SendToWorker(id, msg);
  }
  for (const std::string& id : registry_.DueForHeartbeat()) {
    v1::CoordinatorToWorker hb;
    hb.mutable_heartbeat();
    SendToWorker(id, hb);
  }
  scheduler_->ApplyRetention();  // --keep-finished, and a bounded step of store shrinking
}

Status Coordinator::Server::Loop() {
  const auto max_wait = std::max(std::chrono::milliseconds(1), opt().heartbeat_interval / 2);
  while (!owner_->stop_) {
    auto wait = max_wait;
    const auto next = scheduler_->NextDeadline();
    const auto now = owner_->clock_->Now();
    if (next != transport::Clock::TimePoint::max()) {
      wait = std::clamp(std::chrono::duration_cast<std::chrono::milliseconds>(next - now),
                        std::chrono::milliseconds(0), max_wait);
    }
    zmq::pollitem_t items[] = {
        {workers_.handle(), 0, ZMQ_POLLIN, 0},
        {clients_.handle(), 0, ZMQ_POLLIN, 0},
        {control_.handle(), 0, ZMQ_POLLIN, 0},
        {worker_monitor_ ? worker_monitor_->socket().handle() : nullptr, 0, ZMQ_POLLIN, 0},
        {client_monitor_ ? client_monitor_->socket().handle() : nullptr, 0, ZMQ_POLLIN, 0}};
    try {
      zmq::poll(items, worker_monitor_ ? 5 : 3, wait);
    } catch (const zmq::error_t& e) {
      if (e.num() == ETERM) return OkStatus();
      if (e.num() != EINTR) return InternalError(std::string("poll: ") + e.what());
    }
    try {
      const auto turn = owner_->clock_->Now();
      // A stall long enough for a worker to give up on us: it hears nothing for the stall plus
      // up to one interval, and gives up after interval * liveness.
      const auto stall =
          std::max(opt().heartbeat_interval, opt().heartbeat_interval * (opt().liveness - 1));
      if (last_turn_ != transport::Clock::TimePoint{} && turn - last_turn_ >= stall) {
        log_->warn(
            "the coordinator stalled for {} ms; workers silent since are not blamed",
            std::chrono::duration_cast<std::chrono::milliseconds>(turn - last_turn_).count());
        last_stall_end_ = turn;
      }
      last_turn_ = turn;
      // Read what is queued (heartbeats above all) before judging anyone silent; a bounded
      // batch per turn so neither socket starves the other.
      bool workers_drained = true;
      if (items[0].revents & ZMQ_POLLIN) {
        // The batch's results are committed before anything of them is visible: the status
        // replies and dispatches below come after.
        JobStore::Batch batch(store_.get());
        int n = 0;
        while (n < kMaxMessagesPerTurn && HandleWorkerMessage()) ++n;
        workers_drained = n < kMaxMessagesPerTurn;
        CommitTick(batch);
      }
      if (items[1].revents & ZMQ_POLLIN) {
        // Submits, cancels and retries of one turn: one commit, then the replies.
        JobStore::Batch batch(store_.get());
        defer_replies_ = true;
        for (int n = 0; n < kMaxMessagesPerTurn && HandleClientMessage(); ++n) {
        }
        defer_replies_ = false;
        CommitTick(batch);
        FlushReplies();
        PostDeferredPlans();
      }
      if (items[2].revents & ZMQ_POLLIN) {
        zmq::message_t m;
        while (control_.recv(m, zmq::recv_flags::dontwait)) {
        }
      }
      if (worker_monitor_ && (items[3].revents & ZMQ_POLLIN)) {
        LogHandshakeFailures(*worker_monitor_, "worker");
      }
      if (client_monitor_ && (items[4].revents & ZMQ_POLLIN)) {
        LogHandshakeFailures(*client_monitor_, "client");
      }
      std::vector<Dispatch> dispatches;
      {
        // One commit for the tick's plans, ends, evictions and attempts, before any is sent.
        JobStore::Batch batch(store_.get());
        finish_pool_->RunCompletions();
        plan_pool_->RunCompletions();
        dispatches = Housekeeping(workers_drained);
        CommitTick(batch);
      }
      SendWork(std::move(dispatches));
      PostFinishes();
      PostGlobalBuilds();
      AnswerWatches(/*all=*/false);
      if (metrics_hook_) metrics_hook_->MaybePublish(*scheduler_, registry_, /*force=*/false);
    } catch (...) {
      // Nothing escapes the server thread: the coordinator keeps serving.
      log_->error("{}", FromException("server loop").ToString());
      defer_replies_ = false;
      FlushReplies();
      PostDeferredPlans();
    }
  }
  AnswerWatches(/*all=*/true);
  // Tell the workers, so they reconnect to the next coordinator without waiting for liveness.
  for (const auto& [id, w] : registry_.workers()) {
    v1::CoordinatorToWorker bye;
    bye.mutable_disconnect()->set_reason("coordinator shutting down");
    (void)transport::SendEnvelope(workers_, &id, bye, opt().max_message_bytes);
  }
  plan_pool_.reset();
  finish_pool_.reset();
  worker_monitor_.reset();
  client_monitor_.reset();
  return OkStatus();
}

Coordinator::Coordinator(zmq::context_t& context, const JobBackend* backend,
                         const transport::Clock* clock, CoordinatorOptions options)
    : context_(context),
      backend_(backend),
      clock_(clock),
      options_(std::move(options)),
      control_endpoint_(UniqueInproc(this, "control")) {}

Coordinator::~Coordinator() {
  Stop();
  if (thread_.joinable()) thread_.join();
}

Status Coordinator::Start() {
  thread_ = std::thread([this] {
    std::unique_ptr<Server> server;
    Status st;
    try {
      server = std::make_unique<Server>(this);
      st = server->Setup();
    } catch (...) {
      st = FromException("coordinator start-up");
    }
    {
      std::lock_guard<std::mutex> lock(mu_);
      started_ = true;
      start_status_ = st;
    }
    cv_.notify_all();
    if (!st.ok()) {
      run_status_ = st;
      return;
    }
    try {
      run_status_ = server->Loop();
    } catch (...) {
      run_status_ = FromException("coordinator");
    }
  });
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait(lock, [&] { return started_; });
  return start_status_;
}

void Coordinator::Stop() {
  if (stop_.exchange(true)) return;
  // Wake the server thread at once (a socket owned by this thread only for this send).
  try {
    zmq::socket_t wake(context_, zmq::socket_type::push);
    wake.set(zmq::sockopt::linger, 0);
    wake.connect(control_endpoint_);
    wake.send(zmq::str_buffer("s"), zmq::send_flags::dontwait);
  } catch (const zmq::error_t&) {
    // The loop also sees stop_ within half a heartbeat interval.
  }
}

Status Coordinator::Wait() {
  if (thread_.joinable()) thread_.join();
  return run_status_;
}

}  // namespace lodge::coordinator
