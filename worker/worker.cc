#include "worker/worker.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <exception>
#include <new>
#include <zmq_addon.hpp>

#include "common/base/logging.h"
#include "common/transport/envelope.h"
#include "common/transport/handshake_monitor.h"
#include "common/transport/status_convert.h"
#include "lodge/v1/worker.pb.h"

namespace lodge::worker {
namespace {

std::string DefaultName() {
  char host[256] = {0};
  if (gethostname(host, sizeof host - 1) != 0) std::strcpy(host, "localhost");
  return std::string(host) + ":" + std::to_string(getpid());
}

// Sets a cancel flag and wakes an executor blocked in flag.wait(false).
void Cancel(std::atomic<bool>& flag) {
  flag.store(true);
  flag.notify_all();
}

// Error codes with which a coordinator refuses a READY for good (proto/README.md §5.1).
bool IsPermanentRejection(v1::ErrorCode code) {
  return code == v1::FAILED_PRECONDITION || code == v1::UNIMPLEMENTED ||
         code == v1::INVALID_ARGUMENT || code == v1::PERMISSION_DENIED;
}

std::string Key(const std::string& job, int idx, int attempt, v1::TaskKind kind) {
  return job + (kind == v1::TASK_GLOBAL ? "/g" : "/") + std::to_string(idx) + "/" +
         std::to_string(attempt);
}

// The (job, window, attempt, kind) a task or result names.
template <typename M>
v1::SegmentRef RefOf(const M& m, v1::TaskKind kind) {
  v1::SegmentRef ref;
  ref.set_job_id(m.job_id());
  ref.set_window_index(m.window_index());
  ref.set_attempt(m.attempt());
  ref.set_kind(kind);
  return ref;
}

std::string Key(const v1::SegmentRef& r) {
  return Key(r.job_id(), r.window_index(), r.attempt(), r.kind());
}

// A result envelope for `ref`: SegmentResult or GlobalResult (the same fields).
template <typename R>
void FillResult(const v1::SegmentRef& ref, StatusOr<v1::Tensor> motion, double seconds, R* r) {
  r->set_job_id(ref.job_id());
  r->set_window_index(ref.window_index());
  r->set_attempt(ref.attempt());
  r->set_compute_seconds(seconds);
  if (motion.ok()) {
    *r->mutable_motion() = *std::move(motion);
  } else {
    transport::StatusToProto(motion.status(), r->mutable_error());
  }
}

v1::WorkerToCoordinator ResultMessage(const v1::SegmentRef& ref, StatusOr<v1::Tensor> motion,
                                      double seconds) {
  v1::WorkerToCoordinator msg;
  if (ref.kind() == v1::TASK_GLOBAL) {
    FillResult(ref, std::move(motion), seconds, msg.mutable_global_result());
  } else {
    FillResult(ref, std::move(motion), seconds, msg.mutable_result());
  }
  return msg;
}

// The task a result envelope answers (kind included); false for other messages.
bool ResultRef(const v1::WorkerToCoordinator& m, v1::SegmentRef* ref) {
  if (m.has_result())
    *ref = RefOf(m.result(), v1::TASK_SEGMENT);
  else if (m.has_global_result())
    *ref = RefOf(m.global_result(), v1::TASK_GLOBAL);
  else
    return false;
  return true;
}

}  // namespace

Worker::Worker(zmq::context_t& context, const SegmentExecutor* executor,
               const transport::Clock* clock, WorkerOptions options)
    : context_(context),
      executor_(executor),
      clock_(clock),
      options_(std::move(options)),
      results_endpoint_([this] {
        char buf[64];
        std::snprintf(buf, sizeof buf, "inproc://lodge-worker-%p-results",
                      static_cast<void*>(this));
        return std::string(buf);
      }()) {
  if (options_.name.empty()) options_.name = DefaultName();
  options_.capacity = std::max(1, options_.capacity);
  options_.threads = std::max(1, options_.threads);
}

Worker::~Worker() {
  Stop();
  (void)Wait();
}

Status Worker::Start() {
  if (options_.coordinator_endpoint.empty()) {
    return InvalidArgumentError("worker needs a coordinator endpoint (--connect)");
  }
  if (!options_.server_public_key.empty() && !options_.client_keys) {
    return InvalidArgumentError("a coordinator CURVE key needs a worker key pair (--key)");
  }
  socket_thread_ = std::thread([this] {
    try {
      SocketLoop();
    } catch (const std::exception& e) {  // nothing escapes a thread
      run_status_ = InternalError(std::string("worker socket thread: ") + e.what());
      GetLogger("worker")->error("{}", run_status_.ToString());
    }
  });
  for (int i = 0; i < options_.capacity; ++i)
    compute_threads_.emplace_back([this] { ComputeLoop(); });
  return OkStatus();
}

void Worker::Stop() {
  if (stop_.exchange(true)) return;
  try {
    zmq::socket_t wake(context_, zmq::socket_type::push);
    wake.set(zmq::sockopt::linger, 0);
    wake.connect(results_endpoint_);
    wake.send(zmq::str_buffer("stop"), zmq::send_flags::dontwait);
  } catch (const zmq::error_t&) {
    // The socket loop notices stop_ within a heartbeat interval.
  }
}

Status Worker::Wait() {
  if (socket_thread_.joinable()) socket_thread_.join();
  queue_.Close();
  for (auto& t : compute_threads_) {
    if (t.joinable()) t.join();
  }
  return run_status_;
}

void Worker::ComputeLoop() {
  zmq::socket_t out(context_, zmq::socket_type::push);
  out.set(zmq::sockopt::linger, 0);
  out.connect(results_endpoint_);
  for (;;) {
    std::optional<Task> next = queue_.Pop();
    if (!next) return;
    Task& t = *next;
    const v1::SegmentRef ref =
        t.global ? RefOf(*t.global, v1::TASK_GLOBAL) : RefOf(t.task, v1::TASK_SEGMENT);
    const auto t0 = std::chrono::steady_clock::now();
    StatusOr<v1::Tensor> motion = CancelledError("segment cancelled");
    if (!t.cancelled->load()) {
      try {
        motion = t.global ? executor_->RunGlobal(*t.global, options_.threads, *t.cancelled)
                          : executor_->Run(t.task, options_.threads, *t.cancelled);
      } catch (const std::bad_alloc&) {
        motion = ResourceExhaustedError("segment: out of memory");
      } catch (const std::exception& e) {
        motion = InternalError(std::string("segment: ") + e.what());
      } catch (...) {
        motion = InternalError("segment: unknown exception");
      }
    }
    if (motion.ok() && t.cancelled->load()) motion = CancelledError("segment cancelled");
    const v1::WorkerToCoordinator msg =
        ResultMessage(ref, std::move(motion),
                      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    std::string body;
    msg.SerializeToString(&body);
    std::array<zmq::const_buffer, 2> parts = {zmq::buffer(&t.generation, sizeof t.generation),
                                              zmq::buffer(body)};
    try {
      // Never block: once the socket thread has ended (shutdown) nobody reads the result.
      if (!zmq::send_multipart(out, parts, zmq::send_flags::dontwait)) {
        GetLogger("worker")->info("result of job {} window {} dropped: worker stopping",
                                  ref.job_id(), ref.window_index());
      }
    } catch (const zmq::error_t&) {
      return;  // context terminating
    }
  }
}

// One coordinator connection at a time and the reconnect cycle between them: the socket
// thread's state (the DEALER, its handshake monitor, the in-flight tasks, liveness, backoff)
// and the steps of one loop turn. Lives on the socket thread only.
class Worker::Connection {
 public:
  enum class PollResult { kInput, kInterrupted, kTerminated };

  explicit Connection(Worker* w)
      : w_(*w),
        opt_(w->options_),
        log_(GetLogger("worker")),
        liveness_(opt_.liveness),
        backoff_(opt_.reconnect_initial),
        last_heard_(w->clock_->Now()),
        last_sent_(last_heard_),
        reconnect_at_(last_heard_) {}  // connect at once

  // Connects when no connection is open and the backoff has passed. False (run_status_ set)
  // when the endpoint or the CURVE setup is unusable.
  bool ConnectIfDue() {
    if (dealer_ || !reconnect_at_ || w_.clock_->Now() < *reconnect_at_) return true;
    reconnect_at_.reset();
    Status st = Connect();
    if (st.ok()) return true;
    w_.run_status_ = st;
    log_->error("{}", st.ToString());
    return false;
  }

  // Waits for input on `results`, the DEALER and the handshake monitor, up to a heartbeat
  // interval (or until the reconnect time, when disconnected).
  PollResult Poll(zmq::socket_t& results) {
    auto wait = opt_.heartbeat_interval;
    if (!dealer_ && reconnect_at_) {
      wait = std::clamp(
          std::chrono::duration_cast<std::chrono::milliseconds>(*reconnect_at_ - w_.clock_->Now()),
          std::chrono::milliseconds(0), opt_.heartbeat_interval);
    }
    items_ = {{results.handle(), 0, ZMQ_POLLIN, 0}};
    if (dealer_) items_.push_back({dealer_->handle(), 0, ZMQ_POLLIN, 0});
    if (monitor_) items_.push_back({monitor_->socket().handle(), 0, ZMQ_POLLIN, 0});
    try {
      zmq::poll(items_.data(), items_.size(), wait);
    } catch (const zmq::error_t& e) {
      return e.num() == ETERM ? PollResult::kTerminated : PollResult::kInterrupted;
    }
    return PollResult::kInput;
  }
  bool results_ready() const { return (items_[0].revents & ZMQ_POLLIN) != 0; }
  bool dealer_ready() const {
    return dealer_ && items_.size() > 1 && (items_[1].revents & ZMQ_POLLIN);
  }
  bool monitor_ready() const {
    return monitor_ && items_.size() > 2 && (items_[2].revents & ZMQ_POLLIN);
  }

  // The compute threads' results: those of this connection go to the coordinator; those of an
  // earlier one are dropped (the coordinator has requeued them).
  void ForwardResults(zmq::socket_t& results) {
    std::vector<zmq::message_t> parts;
    while (zmq::recv_multipart(results, std::back_inserter(parts), zmq::recv_flags::dontwait)) {
      if (parts.size() == 2 && parts[0].size() == sizeof(uint64_t)) {
        uint64_t gen;
        std::memcpy(&gen, parts[0].data(), sizeof gen);
        v1::WorkerToCoordinator msg;
        v1::SegmentRef ref;
        if (gen == generation_ && dealer_ &&
            msg.ParseFromArray(parts[1].data(), static_cast<int>(parts[1].size())) &&
            ResultRef(msg, &ref)) {
          in_flight_.erase(Key(ref));
          const bool failed =
              msg.has_result() ? msg.result().has_error() : msg.global_result().has_error();
          if (!failed) ++w_.segments_done_;
          Send(msg);
        }
      }
      parts.clear();
    }
  }

  // CURVE handshake failures. False (run_status_ set) when the coordinator refuses our key.
  bool CheckHandshakes() {
    bool fatal = false;
    for (const transport::HandshakeFailure& f : monitor_->Drain()) {
      if (f.authentication) {
        // The coordinator's allow-list refuses our key: no retry can change that.
        w_.run_status_ = PermissionDeniedError(
            "coordinator " + opt_.coordinator_endpoint + " refused this worker: " + f.what +
            "; add this worker's public key to its --allow-workers. Not retrying");
        log_->error("{}", w_.run_status_.ToString());
        fatal = true;
      } else {
        log_->warn("handshake with {} failed: {}", opt_.coordinator_endpoint, f.what);
      }
    }
    return !fatal;
  }

  // Every message waiting on the DEALER. False (run_status_ set) when the coordinator refused
  // READY for good.
  bool ReceiveMessages() {
    for (;;) {
      auto env =
          transport::ReceiveEnvelope(*dealer_, /*from_router=*/false, opt_.max_message_bytes);
      if (!env.ok()) {
        if (env.status().code() == StatusCode::kUnavailable) return true;
        log_->warn("rejected message from coordinator: {}", env.status().ToString());
        continue;
      }
      v1::CoordinatorToWorker msg;
      Status st = transport::ParseEnvelopeBody(env->body, &msg, "coordinator");
      if (!st.ok()) {
        log_->warn("{}", st.ToString());
        continue;
      }
      liveness_ = opt_.liveness;
      last_heard_ = w_.clock_->Now();
      if (msg.has_error() && !accepted_ && IsPermanentRejection(msg.error().code())) {
        // READY refused for a reason a reconnect cannot change (a model hash or protocol
        // version mismatch, a bad capacity): stop with the reason instead of retrying.
        w_.run_status_ = transport::StatusFromProto(msg.error())
                             .WithContext("coordinator " + opt_.coordinator_endpoint +
                                          " refused this worker; not retrying");
        log_->error("{}", w_.run_status_.ToString());
        return false;
      }
      if (msg.has_heartbeat() || msg.has_segment() || msg.has_cancel() || msg.has_global()) {
        accepted_ = true;
        backoff_ = opt_.reconnect_initial;  // only a working connection resets the backoff
      }
      if (msg.has_segment() || msg.has_global()) {
        QueueTask(msg);
      } else if (msg.has_cancel()) {
        auto it = in_flight_.find(Key(msg.cancel().segment()));
        if (it != in_flight_.end()) Cancel(*it->second.second);
      } else if (msg.has_error()) {
        log_->error("coordinator: {}", transport::StatusFromProto(msg.error()).ToString());
      } else if (msg.has_disconnect()) {
        Drop("coordinator disconnected us: " + msg.disconnect().reason());
        return true;
      } else if (!msg.has_heartbeat()) {
        log_->warn("unknown message type from coordinator; ignored");
      }
    }
  }

  // Liveness and heartbeats: an interval with nothing heard costs a point (at zero the
  // connection is dropped); an interval with nothing sent sends a HEARTBEAT.
  void KeepAlive() {
    if (!dealer_) return;
    const auto now = w_.clock_->Now();
    if (now - last_heard_ >= opt_.heartbeat_interval) {
      last_heard_ = now;
      if (--liveness_ <= 0) {
        Drop("coordinator silent for " +
             std::to_string(opt_.heartbeat_interval.count() * opt_.liveness) + " ms");
        return;
      }
    }
    if (now - last_sent_ >= opt_.heartbeat_interval) {
      v1::WorkerToCoordinator hb;
      hb.mutable_heartbeat();
      Send(hb);
    }
  }

  // Shutdown: hands back what is in flight in a DISCONNECT and cancels it locally.
  void HandBack() {
    if (!dealer_) return;
    v1::WorkerToCoordinator bye;
    bye.mutable_disconnect()->set_reason(w_.stop_ ? "worker shutting down" : "worker failed");
    for (auto& [key, ref_flag] : in_flight_) {
      *bye.mutable_disconnect()->add_handed_back() = ref_flag.first;
      Cancel(*ref_flag.second);
    }
    Send(bye);
    log_->info("worker {} stopped; handed back {} segment(s)", opt_.name, in_flight_.size());
  }

 private:
  // A fresh DEALER (and handshake monitor with CURVE) and READY.
  Status Connect() {
    try {
      zmq::socket_t s(w_.context_, zmq::socket_type::dealer);
      s.set(zmq::sockopt::linger, 0);
      s.set(zmq::sockopt::maxmsgsize,
            static_cast<int64_t>(opt_.max_message_bytes) + transport::kZmqMaxMsgSlackBytes);
      if (!opt_.server_public_key.empty()) {
        LODGE_RETURN_IF_ERROR(
            transport::ConfigureCurveClient(s, opt_.server_public_key, *opt_.client_keys));
      }
      s.connect(opt_.coordinator_endpoint);
      dealer_.emplace(std::move(s));
      if (!opt_.server_public_key.empty()) {
        LODGE_ASSIGN_OR_RETURN(
            monitor_, transport::HandshakeMonitor::Attach(w_.context_, *dealer_,
                                                          "worker-" + std::to_string(generation_)));
      }
    } catch (const zmq::error_t& e) {
      return InvalidArgumentError("coordinator endpoint '" + opt_.coordinator_endpoint +
                                  "': " + e.what());
    }
    const SegmentExecutor& executor = *w_.executor_;
    v1::WorkerToCoordinator ready;
    ready.mutable_ready()->set_protocol_version(transport::kProtocolVersion);
    ready.mutable_ready()->set_model_hash(executor.model_hash());
    ready.mutable_ready()->set_capacity(opt_.capacity);
    ready.mutable_ready()->set_threads(opt_.threads);
    ready.mutable_ready()->set_name(opt_.name);
    ready.mutable_ready()->set_numerics(executor.numerics());
    if (opt_.global_tasks && executor.runs_global()) {
      ready.mutable_ready()->add_capabilities(std::string(transport::kCapabilityGlobalTask));
    }
    Send(ready);
    liveness_ = opt_.liveness;
    last_heard_ = w_.clock_->Now();
    log_->info("worker {} connecting to {} (capacity {}, {} threads)", opt_.name,
               opt_.coordinator_endpoint, opt_.capacity, opt_.threads);
    return OkStatus();
  }

  // Closes the connection and schedules the next one after the backoff (doubling).
  void Drop(const std::string& why) {
    // Segments of this connection have been (or will be) requeued by the coordinator.
    for (auto& [key, ref_flag] : in_flight_) Cancel(*ref_flag.second);
    in_flight_.clear();
    monitor_.reset();
    dealer_.reset();
    accepted_ = false;
    ++generation_;
    log_->warn("{}; reconnecting to {} in {} ms", why, opt_.coordinator_endpoint, backoff_.count());
    reconnect_at_ = w_.clock_->Now() + backoff_;
    backoff_ = std::min(backoff_ * 2, opt_.reconnect_max);
  }

  void Send(const v1::WorkerToCoordinator& m) {
    if (!dealer_) return;
    Status st = transport::SendEnvelope(*dealer_, nullptr, m, opt_.max_message_bytes);
    v1::SegmentRef ref;
    if (st.code() == StatusCode::kResourceExhausted && ResultRef(m, &ref)) {
      // A result the coordinator would drop unseen: report why instead, so the window fails
      // with a reason rather than waiting for its deadline.
      const v1::WorkerToCoordinator error = ResultMessage(ref, st.WithContext("segment result"), 0);
      st = transport::SendEnvelope(*dealer_, nullptr, error, opt_.max_message_bytes);
    }
    if (!st.ok()) log_->warn("send to {}: {}", opt_.coordinator_endpoint, st.ToString());
    last_sent_ = w_.clock_->Now();
  }

  // A segment or global task for the compute threads, tracked until its result is sent.
  void QueueTask(v1::CoordinatorToWorker& msg) {
    auto flag = std::make_shared<std::atomic<bool>>(false);
    Task task{{}, std::nullopt, generation_, flag};
    v1::SegmentRef ref;
    if (msg.has_global()) {
      // A worker that did not advertise the capability answers UNIMPLEMENTED (the executor's
      // default), so the coordinator fails the window with the reason.
      ref = RefOf(msg.global(), v1::TASK_GLOBAL);
      task.global = std::move(*msg.mutable_global());
    } else {
      ref = RefOf(msg.segment(), v1::TASK_SEGMENT);
      task.task = std::move(*msg.mutable_segment());
    }
    in_flight_[Key(ref)] = {ref, flag};
    w_.queue_.Push(std::move(task));
  }

  Worker& w_;
  const WorkerOptions& opt_;
  std::shared_ptr<spdlog::logger> log_;
  uint64_t generation_ = 0;  // counts connections; a task carries the one it came on
  std::optional<zmq::socket_t> dealer_;
  std::unique_ptr<transport::HandshakeMonitor> monitor_;  // of `dealer_`; reset before it
  bool accepted_ = false;  // the coordinator answered READY on this connection (not an error)
  // In-flight segments of the current connection: key -> (ref, cancel flag).
  std::map<std::string, std::pair<v1::SegmentRef, std::shared_ptr<std::atomic<bool>>>> in_flight_;
  int liveness_;
  std::chrono::milliseconds backoff_;
  transport::Clock::TimePoint last_heard_, last_sent_;
  std::optional<transport::Clock::TimePoint> reconnect_at_;
  std::vector<zmq::pollitem_t> items_;  // of the last Poll: results, dealer, monitor
};

void Worker::SocketLoop() {
  zmq::socket_t results(context_, zmq::socket_type::pull);
  results.set(zmq::sockopt::linger, 0);
  results.bind(results_endpoint_);
  Connection connection(this);
  while (!stop_) {
    if (!connection.ConnectIfDue()) break;
    const Connection::PollResult polled = connection.Poll(results);
    if (polled == Connection::PollResult::kTerminated) break;
    if (polled == Connection::PollResult::kInterrupted) continue;
    if (connection.results_ready()) connection.ForwardResults(results);
    if (connection.monitor_ready() && !connection.CheckHandshakes()) break;
    const bool refused = connection.dealer_ready() && !connection.ReceiveMessages();
    connection.KeepAlive();
    if (refused) break;
  }
  connection.HandBack();
  queue_.ForEach([](Task& t) { Cancel(*t.cancelled); });
}

}  // namespace lodge::worker
