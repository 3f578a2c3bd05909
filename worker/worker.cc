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
  {
    std::lock_guard<std::mutex> lock(mu_);
    compute_stop_ = true;
  }
  cv_.notify_all();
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
    Task t;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] { return compute_stop_ || !queue_.empty(); });
      if (compute_stop_) return;
      t = std::move(queue_.front());
      queue_.pop_front();
    }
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

void Worker::SocketLoop() {
  auto log = GetLogger("worker");
  zmq::socket_t results(context_, zmq::socket_type::pull);
  results.set(zmq::sockopt::linger, 0);
  results.bind(results_endpoint_);

  uint64_t generation = 0;
  std::optional<zmq::socket_t> dealer;
  std::unique_ptr<transport::HandshakeMonitor> monitor;  // of `dealer`; reset before it
  bool accepted = false;  // the coordinator answered READY on this connection (not with an error)
  // In-flight segments of the current connection: key -> cancel flag.
  std::map<std::string, std::pair<v1::SegmentRef, std::shared_ptr<std::atomic<bool>>>> in_flight;
  int liveness = options_.liveness;
  auto backoff = options_.reconnect_initial;
  auto last_heard = clock_->Now(), last_sent = clock_->Now();
  std::optional<transport::Clock::TimePoint> reconnect_at = clock_->Now();  // connect at once

  auto send = [&](const v1::WorkerToCoordinator& m) {
    if (!dealer) return;
    Status st = transport::SendEnvelope(*dealer, nullptr, m, options_.max_message_bytes);
    v1::SegmentRef ref;
    if (st.code() == StatusCode::kResourceExhausted && ResultRef(m, &ref)) {
      // A result the coordinator would drop unseen: report why instead, so the window fails
      // with a reason rather than waiting for its deadline.
      const v1::WorkerToCoordinator error = ResultMessage(ref, st.WithContext("segment result"), 0);
      st = transport::SendEnvelope(*dealer, nullptr, error, options_.max_message_bytes);
    }
    if (!st.ok()) log->warn("send to {}: {}", options_.coordinator_endpoint, st.ToString());
    last_sent = clock_->Now();
  };
  auto drop_connection = [&](const std::string& why) {
    // Segments of this connection have been (or will be) requeued by the coordinator.
    for (auto& [key, ref_flag] : in_flight) Cancel(*ref_flag.second);
    in_flight.clear();
    monitor.reset();
    dealer.reset();
    accepted = false;
    ++generation;
    log->warn("{}; reconnecting to {} in {} ms", why, options_.coordinator_endpoint,
              backoff.count());
    reconnect_at = clock_->Now() + backoff;
    backoff = std::min(backoff * 2, options_.reconnect_max);
  };
  auto connect = [&]() -> Status {
    try {
      zmq::socket_t s(context_, zmq::socket_type::dealer);
      s.set(zmq::sockopt::linger, 0);
      s.set(zmq::sockopt::maxmsgsize,
            static_cast<int64_t>(options_.max_message_bytes) + transport::kZmqMaxMsgSlackBytes);
      if (!options_.server_public_key.empty()) {
        LODGE_RETURN_IF_ERROR(
            transport::ConfigureCurveClient(s, options_.server_public_key, *options_.client_keys));
      }
      s.connect(options_.coordinator_endpoint);
      dealer.emplace(std::move(s));
      if (!options_.server_public_key.empty()) {
        LODGE_ASSIGN_OR_RETURN(
            monitor, transport::HandshakeMonitor::Attach(context_, *dealer,
                                                         "worker-" + std::to_string(generation)));
      }
    } catch (const zmq::error_t& e) {
      return InvalidArgumentError("coordinator endpoint '" + options_.coordinator_endpoint +
                                  "': " + e.what());
    }
    v1::WorkerToCoordinator ready;
    ready.mutable_ready()->set_protocol_version(transport::kProtocolVersion);
    ready.mutable_ready()->set_model_hash(executor_->model_hash());
    ready.mutable_ready()->set_capacity(options_.capacity);
    ready.mutable_ready()->set_threads(options_.threads);
    ready.mutable_ready()->set_name(options_.name);
    ready.mutable_ready()->set_numerics(executor_->numerics());
    if (options_.global_tasks && executor_->runs_global()) {
      ready.mutable_ready()->add_capabilities(std::string(transport::kCapabilityGlobalTask));
    }
    send(ready);
    liveness = options_.liveness;
    last_heard = clock_->Now();
    log->info("worker {} connecting to {} (capacity {}, {} threads)", options_.name,
              options_.coordinator_endpoint, options_.capacity, options_.threads);
    return OkStatus();
  };

  bool fatal = false;
  while (!stop_ && !fatal) {
    if (!dealer && reconnect_at && clock_->Now() >= *reconnect_at) {
      reconnect_at.reset();
      Status st = connect();
      if (!st.ok()) {
        run_status_ = st;
        log->error("{}", st.ToString());
        break;
      }
    }
    auto wait = options_.heartbeat_interval;
    if (!dealer && reconnect_at) {
      wait = std::clamp(
          std::chrono::duration_cast<std::chrono::milliseconds>(*reconnect_at - clock_->Now()),
          std::chrono::milliseconds(0), options_.heartbeat_interval);
    }
    std::vector<zmq::pollitem_t> items = {{results.handle(), 0, ZMQ_POLLIN, 0}};
    if (dealer) items.push_back({dealer->handle(), 0, ZMQ_POLLIN, 0});
    if (monitor) items.push_back({monitor->socket().handle(), 0, ZMQ_POLLIN, 0});
    try {
      zmq::poll(items.data(), items.size(), wait);
    } catch (const zmq::error_t& e) {
      if (e.num() == ETERM) break;
      continue;
    }
    if (items[0].revents & ZMQ_POLLIN) {
      std::vector<zmq::message_t> parts;
      while (zmq::recv_multipart(results, std::back_inserter(parts), zmq::recv_flags::dontwait)) {
        if (parts.size() == 2 && parts[0].size() == sizeof(uint64_t)) {
          uint64_t gen;
          std::memcpy(&gen, parts[0].data(), sizeof gen);
          v1::WorkerToCoordinator msg;
          v1::SegmentRef ref;
          if (gen == generation && dealer &&
              msg.ParseFromArray(parts[1].data(), static_cast<int>(parts[1].size())) &&
              ResultRef(msg, &ref)) {
            in_flight.erase(Key(ref));
            const bool failed =
                msg.has_result() ? msg.result().has_error() : msg.global_result().has_error();
            if (!failed) ++segments_done_;
            send(msg);
          }
        }
        parts.clear();
      }
    }
    if (monitor && items.size() > 2 && (items[2].revents & ZMQ_POLLIN)) {
      for (const transport::HandshakeFailure& f : monitor->Drain()) {
        if (f.authentication) {
          // The coordinator's allow-list refuses our key: no retry can change that.
          run_status_ = PermissionDeniedError(
              "coordinator " + options_.coordinator_endpoint + " refused this worker: " + f.what +
              "; add this worker's public key to its --allow-workers. Not retrying");
          log->error("{}", run_status_.ToString());
          fatal = true;
        } else {
          log->warn("handshake with {} failed: {}", options_.coordinator_endpoint, f.what);
        }
      }
      if (fatal) break;
    }
    if (dealer && items.size() > 1 && (items[1].revents & ZMQ_POLLIN)) {
      for (;;) {
        auto env =
            transport::ReceiveEnvelope(*dealer, /*from_router=*/false, options_.max_message_bytes);
        if (!env.ok()) {
          if (env.status().code() == StatusCode::kUnavailable) break;
          log->warn("rejected message from coordinator: {}", env.status().ToString());
          continue;
        }
        v1::CoordinatorToWorker msg;
        Status st = transport::ParseEnvelopeBody(env->body, &msg, "coordinator");
        if (!st.ok()) {
          log->warn("{}", st.ToString());
          continue;
        }
        liveness = options_.liveness;
        last_heard = clock_->Now();
        if (msg.has_error() && !accepted && IsPermanentRejection(msg.error().code())) {
          // READY refused for a reason a reconnect cannot change (a model hash or protocol
          // version mismatch, a bad capacity): stop with the reason instead of retrying.
          run_status_ = transport::StatusFromProto(msg.error())
                            .WithContext("coordinator " + options_.coordinator_endpoint +
                                         " refused this worker; not retrying");
          log->error("{}", run_status_.ToString());
          fatal = true;
          break;
        }
        if (msg.has_heartbeat() || msg.has_segment() || msg.has_cancel() || msg.has_global()) {
          accepted = true;
          backoff = options_.reconnect_initial;  // only a working connection resets the backoff
        }
        if (msg.has_segment() || msg.has_global()) {
          auto flag = std::make_shared<std::atomic<bool>>(false);
          Task task{{}, std::nullopt, generation, flag};
          v1::SegmentRef ref;
          if (msg.has_global()) {
            // A worker that did not advertise the capability answers UNIMPLEMENTED (the
            // executor's default), so the coordinator fails the window with the reason.
            ref = RefOf(msg.global(), v1::TASK_GLOBAL);
            task.global = std::move(*msg.mutable_global());
          } else {
            ref = RefOf(msg.segment(), v1::TASK_SEGMENT);
            task.task = std::move(*msg.mutable_segment());
          }
          in_flight[Key(ref)] = {ref, flag};
          {
            std::lock_guard<std::mutex> lock(mu_);
            queue_.push_back(std::move(task));
          }
          cv_.notify_one();
        } else if (msg.has_cancel()) {
          auto it = in_flight.find(Key(msg.cancel().segment()));
          if (it != in_flight.end()) Cancel(*it->second.second);
        } else if (msg.has_error()) {
          log->error("coordinator: {}", transport::StatusFromProto(msg.error()).ToString());
        } else if (msg.has_disconnect()) {
          drop_connection("coordinator disconnected us: " + msg.disconnect().reason());
          break;
        } else if (!msg.has_heartbeat()) {
          log->warn("unknown message type from coordinator; ignored");
        }
      }
    }
    if (dealer) {
      const auto now = clock_->Now();
      if (now - last_heard >= options_.heartbeat_interval) {
        last_heard = now;
        if (--liveness <= 0) {
          drop_connection("coordinator silent for " +
                          std::to_string(options_.heartbeat_interval.count() * options_.liveness) +
                          " ms");
          continue;
        }
      }
      if (now - last_sent >= options_.heartbeat_interval) {
        v1::WorkerToCoordinator hb;
        hb.mutable_heartbeat();
        send(hb);
      }
    }
  }
  // Shutdown: hand back what is in flight and cancel it locally.
  if (dealer) {
    v1::WorkerToCoordinator bye;
    bye.mutable_disconnect()->set_reason(stop_ ? "worker shutting down" : "worker failed");
    for (auto& [key, ref_flag] : in_flight) {
      *bye.mutable_disconnect()->add_handed_back() = ref_flag.first;
      Cancel(*ref_flag.second);
    }
    send(bye);
    log->info("worker {} stopped; handed back {} segment(s)", options_.name, in_flight.size());
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (Task& t : queue_) Cancel(*t.cancelled);
  }
}

}  // namespace lodge::worker
