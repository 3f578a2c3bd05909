// cluster_sim: a scale simulation of one coordinator against N simulated workers (issue 16).
//
// The coordinator is the real one (coordinator::Coordinator: scheduler, SQLite job store on
// disk with WAL + synchronous=FULL, the lodge.v1 protocol over tcp, CURVE off) in a child
// process (this program re-executed with --coordinator-child), so its CPU time and RSS are
// read from /proc/<pid> apart from the simulator's. Its backend is the product
// PipelineBackend of a random tiny bundle, except that Plan() returns a copy of one real plan
// computed at start-up (the song's segment tasks, real sizes: (256, 35) music + (256, 139)
// constraint per window) after waiting --global-ms on one of --global-threads pool threads: a
// simulated global stage (wall time, no CPU). Stitch and the job's output files are real.
//
// The N workers live in this process: N DEALER sockets in one poll loop with one timer heap
// (no thread per worker). Each sends the real READY, heartbeats every interval it has sent
// nothing else, and answers each segment after --segment-s (+- --jitter, uniform: the workers'
// phases spread out as on a real cluster) with the real result of that window (RunSegment of
// the tiny model, computed once at start-up); the loop polls the N sockets at most once per
// --tick-ms (zmq_poll is O(N)), and that wait counts as idle worker time. Cancels drop the
// pending answer. --clients submitter threads (own sockets, one call in flight each) keep
// 2 N + one song's windows queued (JobSpec with a features_path, as on shared storage); a
// status thread asks `status` of the newest job every 50 ms on its own socket.
//
// Measured over a window of --duration-s that starts --warmup-s after the ramp (every worker
// has had its first segment; "ramp s" in the table; the load average is printed too):
//   segments/s       segment-seconds of compute done within the window / segment time / window
//                    (fractional: a segment half inside the window counts one half)
//   efficiency       segments/s / (N / segment time) = the workers' busy fraction
//   coord CPU        utime + stime of the coordinator process (all its threads) / window wall,
//                    and per segment (CPU seconds / segments: robust to other load)
//   server thread    the same for the coordinator's busiest thread (its server thread, which
//                    owns sockets, scheduler and store: the one that cannot be parallelized)
//   RSS              VmRSS and VmHWM of the coordinator process at the end
//   status p50/p99   latency of the status calls within the window
//   simulator CPU    this process's CPU share (the workers, submitters and status client)
//
// Time may be scaled: --speedup K divides the segment time and the global stage time by K
// (heartbeat interval and everything the coordinator does are unscaled), so K = 10 puts 10x
// the per-second load of the unscaled cluster on the coordinator: its CPU share is then K
// times what the real cluster would see.
//
//   cluster_sim [--workers 10,100,500,1000,2000] [--segment-s 16.8] [--speedup 1]
//               [--duration-s D] [--warmup-s W] [--global-ms 0] [--global-threads 1]
//               [--dir /tmp/lodge-cluster-sim] [--store-dir DIR] [--frames 1024]
//               [--tick-ms 2] [--clients 4] [--jitter 0.05]
// Defaults: --workers 10, D = 3 segment times, W = 1 segment time (a short run).
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <queue>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include "common/base/file_util.h"
#include "common/base/npy.h"
#include "common/bundle/config.h"
#include "common/convert/random_bundle.h"
#include "common/pipeline/generate.h"
#include "common/pipeline_wire/segment_convert.h"
#include "common/transport/client.h"
#include "common/transport/clock.h"
#include "common/transport/envelope.h"
#include "common/transport/protocol.h"
#include "coordinator/coordinator.h"
#include "coordinator/pipeline_backend.h"
#include "lodge/v1/worker.pb.h"

namespace {

using namespace lodge;
using Clock = std::chrono::steady_clock;
using Seconds = std::chrono::duration<double>;

constexpr int kGlobalSteps = 2;  // the one real plan at start-up: its values do not matter
constexpr int kStatusPeriodMs = 50;
constexpr auto kMaxRamp = std::chrono::seconds(300);
constexpr int kZmqMaxSockets = 16384;
constexpr size_t kMaxBytes = transport::kDefaultMaxMessageBytes;

struct Flags {
  std::vector<int> workers{10};
  double segment_s = 16.8;  // issue 16: one full-size local window on one core
  double speedup = 1;
  double duration_s = -1, warmup_s = -1;
  double global_ms = 0;
  int global_threads = 1;
  double tick_ms = 2;    // the simulator's poll period
  int clients = 4;       // submitting clients (threads, one socket each)
  double jitter = 0.05;  // segment time uniform in [1 - j, 1 + j] x segment_s / speedup
  int frames = 1024;
  std::string dir = "/tmp/lodge-cluster-sim";
  std::string store_dir;  // the job store's directory (default: dir)
};

int Fail(const Status& st) {
  std::fprintf(stderr, "cluster_sim: %s\n", st.ToString().c_str());
  return 1;
}

// The song every job renders: deterministic features in a file (features_path).
std::string FeaturesPath(const Flags& f) { return f.dir + "/features.npy"; }
std::string BundlePath(const Flags& f) { return f.dir + "/random-tiny.safetensors"; }

v1::JobSpec MakeSpec(const std::string& features_path) {
  v1::JobSpec spec;
  spec.set_song("sim");
  spec.set_features_path(features_path);
  spec.set_global_steps(kGlobalSteps);
  return spec;
}

// The one real plan of the song (inline features for PipelineBackend::Plan).
StatusOr<coordinator::PlannedJob> RealPlan(const coordinator::PipelineBackend& backend,
                                           const std::string& features_path) {
  LODGE_ASSIGN_OR_RETURN(std::string npy, ReadFileString(features_path));
  v1::JobSpec spec = MakeSpec("");
  spec.clear_features_path();
  spec.set_features_npy(std::move(npy));
  return backend.Plan(spec);
}

// The product backend, with the global stage replaced by a copy of one precomputed plan
// handed out after a simulated wait.
class SimBackend final : public coordinator::JobBackend {
 public:
  SimBackend(const coordinator::PipelineBackend* real, coordinator::PlannedJob plan,
             std::chrono::microseconds global_wait)
      : real_(real), plan_(std::move(plan)), global_wait_(global_wait) {}
  const std::string& model_hash() const override { return real_->model_hash(); }
  StatusOr<coordinator::PlannedJob> Plan(const v1::JobSpec&) const override {
    if (global_wait_.count() > 0) std::this_thread::sleep_for(global_wait_);
    return plan_;
  }
  Status ValidateSpec(const v1::JobSpec& spec) const override { return real_->ValidateSpec(spec); }
  StatusOr<std::vector<uint8_t>> Stitch(const std::string& plan,
                                        const std::vector<v1::Tensor>& windows) const override {
    return real_->Stitch(plan, windows);
  }
  Status WriteOutputs(const coordinator::FinishRequest& request,
                      const std::vector<uint8_t>& npy) const override {
    return real_->WriteOutputs(request, npy);
  }
  std::string numerics() const override { return real_->numerics(); }

 private:
  const coordinator::PipelineBackend* real_;
  coordinator::PlannedJob plan_;
  std::chrono::microseconds global_wait_;
};

// ---- the coordinator child process ----------------------------------------------------------

int CoordinatorChild(const Flags& f, int ready_fd, const std::string& store) {
  auto model = pipeline::LodgeModel::Load(BundlePath(f));
  if (!model.ok()) return Fail(model.status());
  coordinator::PipelineBackend real(*model, 1);
  auto plan = RealPlan(real, FeaturesPath(f));
  if (!plan.ok()) return Fail(plan.status());
  const auto wait =
      std::chrono::microseconds(static_cast<int64_t>(f.global_ms * 1000.0 / f.speedup));
  SimBackend backend(&real, *std::move(plan), wait);
  zmq::context_t context;
  transport::SystemClock clock;
  coordinator::CoordinatorOptions opt;
  opt.worker_endpoint = "tcp://127.0.0.1:*";
  opt.client_endpoint = "tcp://127.0.0.1:*";
  opt.store_path = store;
  opt.scheduler.output_dir = f.dir + "/out";
  opt.background_threads = f.global_threads;
  coordinator::Coordinator coord(context, &backend, &clock, opt);
  if (Status st = coord.Start(); !st.ok()) return Fail(st);
  const std::string line = coord.worker_endpoint() + " " + coord.client_endpoint() + " " +
                           backend.model_hash() + " " + backend.numerics() + "\n";
  if (write(ready_fd, line.data(), line.size()) != static_cast<ssize_t>(line.size())) return 1;
  close(ready_fd);
  char c;
  while (read(STDIN_FILENO, &c, 1) > 0) {
  }  // EOF: the simulator is done
  coord.Stop();
  Status st = coord.Wait();
  return st.ok() ? 0 : Fail(st);
}

// ---- /proc readings of the child ------------------------------------------------------------

// utime + stime of a /proc/.../stat file (a process's, or a task's: /proc/P/task/T/stat).
double StatCpuSeconds(const std::string& stat_path) {
  std::ifstream in(stat_path);
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t close_paren = s.rfind(')');
  if (close_paren == std::string::npos) return 0;
  std::istringstream rest(s.substr(close_paren + 2));
  std::string field;
  double utime = 0, stime = 0;
  for (int i = 3; i <= 15 && rest >> field; ++i) {  // fields 14, 15 (1-based)
    if (i == 14) utime = std::atof(field.c_str());
    if (i == 15) stime = std::atof(field.c_str());
  }
  return (utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

double ProcCpuSeconds(pid_t pid) {
  return StatCpuSeconds("/proc/" + std::to_string(pid) + "/stat");
}

// CPU seconds of each thread of `pid` (tid -> seconds).
std::map<std::string, double> ThreadCpuSeconds(pid_t pid) {
  std::map<std::string, double> out;
  const std::string dir = "/proc/" + std::to_string(pid) + "/task";
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const std::string tid = e.path().filename().string();
    out[tid] = StatCpuSeconds(dir + "/" + tid + "/stat");
  }
  return out;
}

// The largest per-thread CPU increase between two readings: the coordinator's server thread
// (the one thread that owns the sockets, the scheduler and the store).
double BusiestThreadSeconds(const std::map<std::string, double>& a,
                            const std::map<std::string, double>& b) {
  double best = 0;
  for (const auto& [tid, s] : b) {
    auto it = a.find(tid);
    best = std::max(best, s - (it == a.end() ? 0.0 : it->second));
  }
  return best;
}

double ProcStatusMb(pid_t pid, const char* key) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key, 0) == 0) return std::atof(line.c_str() + std::strlen(key)) / 1024.0;
  }
  return 0;
}

std::string LoadAverage() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}

// ---- simulated workers -----------------------------------------------------------------------

struct Event {
  Clock::time_point due;
  int worker;
  bool heartbeat;
  uint64_t serial;  // the worker's task serial (a cancel or a new task makes it stale)
  bool operator>(const Event& o) const { return due > o.due; }
};

struct SimWorker {
  zmq::socket_t socket;
  Clock::time_point last_sent;
  bool busy = false;
  uint64_t serial = 0;
  Clock::time_point started;
  std::string job_id;
  int window = 0, attempt = 0;
  bool ever_busy = false;
};

struct RunResult {
  int workers = 0;
  double seg_per_s = 0, efficiency = 0, cpu_share = 0, cpu_ms_per_segment = 0;
  double server_ms_per_segment = 0, server_share = 0, sim_share = 0, ramp_s = -1;
  double rss_mb = 0, hwm_mb = 0, status_p50_ms = 0, status_p99_ms = 0;
  int64_t status_calls = 0, status_errors = 0, disconnects = 0, errors = 0;
  std::string load;
};

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size())))];
}

class Simulation {
 public:
  Simulation(const Flags& f, int n, std::vector<v1::WorkerToCoordinator> results)
      : f_(f),
        n_(n),
        results_(std::move(results)),
        segment_(std::chrono::duration_cast<Clock::duration>(Seconds(f.segment_s / f.speedup))) {}

  StatusOr<RunResult> Run(const std::string& self_exe);

 private:
  void Ready(int i);
  void Send(int i, const v1::WorkerToCoordinator& msg);
  void OnMessage(int i, const v1::CoordinatorToWorker& msg, Clock::time_point now);
  void Fire(const Event& e, Clock::time_point now);
  // The segment time with a uniform +-jitter (mean unchanged), so the workers' phases spread
  // out as on a real cluster instead of staying in step from the common start.
  Clock::duration SegmentTime() {
    if (f_.jitter <= 0) return segment_;
    std::uniform_real_distribution<double> d(1 - f_.jitter, 1 + f_.jitter);
    return std::chrono::duration_cast<Clock::duration>(segment_ * d(rng_));
  }
  std::mt19937_64 rng_{16};
  void Account(const SimWorker& w, Clock::time_point end);
  void Submitter(const std::string& endpoint);
  void StatusProbe(const std::string& endpoint);

  const Flags& f_;
  const int n_;
  std::vector<v1::WorkerToCoordinator> results_;  // per window index
  const Clock::duration segment_;
  std::string model_hash_, numerics_;
  zmq::context_t context_;
  std::vector<SimWorker> workers_;
  std::priority_queue<Event, std::vector<Event>, std::greater<Event>> events_;
  Clock::time_point window_start_, window_end_;
  double busy_seconds_ = 0;  // within the window
  int ever_busy_ = 0;        // workers that got a segment
  double ramp_s_ = -1;       // until every worker got one
  std::atomic<int64_t> completed_{0}, submitted_{0};
  std::atomic<bool> done_{false}, measuring_{false};
  std::mutex mu_;
  std::string newest_job_;         // guarded by mu_
  std::vector<double> status_ms_;  // guarded by mu_
  int64_t status_errors_ = 0;      // guarded by mu_
  int64_t disconnects_ = 0, errors_ = 0;
  std::string submit_error_;  // guarded by mu_
};

void Simulation::Send(int i, const v1::WorkerToCoordinator& msg) {
  Status st =
      transport::SendEnvelope(workers_[static_cast<size_t>(i)].socket, nullptr, msg, kMaxBytes);
  if (!st.ok()) ++errors_;
  workers_[static_cast<size_t>(i)].last_sent = Clock::now();
}

void Simulation::Ready(int i) {
  v1::WorkerToCoordinator ready;
  ready.mutable_ready()->set_protocol_version(transport::kProtocolVersion);
  ready.mutable_ready()->set_model_hash(model_hash_);
  ready.mutable_ready()->set_capacity(1);
  ready.mutable_ready()->set_threads(1);
  ready.mutable_ready()->set_name("sim-" + std::to_string(i));
  ready.mutable_ready()->set_numerics(numerics_);
  Send(i, ready);
}

// The part of worker w's current segment that lies inside the measurement window.
void Simulation::Account(const SimWorker& w, Clock::time_point end) {
  const auto a = std::max(w.started, window_start_), b = std::min(end, window_end_);
  if (b > a) busy_seconds_ += Seconds(b - a).count();
}

void Simulation::OnMessage(int i, const v1::CoordinatorToWorker& msg, Clock::time_point now) {
  SimWorker& w = workers_[static_cast<size_t>(i)];
  switch (msg.kind_case()) {
    case v1::CoordinatorToWorker::kSegment: {
      if (w.busy) Account(w, now);  // a second task replaces the first (capacity 1)
      if (!w.ever_busy) {
        w.ever_busy = true;
        ++ever_busy_;
      }
      w.busy = true;
      w.started = now;
      w.job_id = msg.segment().job_id();
      w.window = msg.segment().window_index();
      w.attempt = msg.segment().attempt();
      events_.push({now + SegmentTime(), i, false, ++w.serial});
      break;
    }
    case v1::CoordinatorToWorker::kCancel:
      if (w.busy && msg.cancel().segment().job_id() == w.job_id &&
          msg.cancel().segment().window_index() == w.window) {
        Account(w, now);
        w.busy = false;
        ++w.serial;
      }
      break;
    case v1::CoordinatorToWorker::kDisconnect:
      ++disconnects_;
      if (w.busy) Account(w, now);
      w.busy = false;
      ++w.serial;
      Ready(i);  // as a real worker would after a reconnect
      break;
    case v1::CoordinatorToWorker::kError:
      ++errors_;
      break;
    default:
      break;
  }
}

void Simulation::Fire(const Event& e, Clock::time_point now) {
  SimWorker& w = workers_[static_cast<size_t>(e.worker)];
  const auto interval = std::chrono::milliseconds(transport::kDefaultHeartbeatMs);
  if (e.heartbeat) {
    if (now - w.last_sent >= interval) {
      v1::WorkerToCoordinator hb;
      hb.mutable_heartbeat();
      Send(e.worker, hb);
    }
    events_.push({w.last_sent + interval, e.worker, true, 0});
    return;
  }
  if (!w.busy || e.serial != w.serial) return;  // cancelled or replaced
  const size_t idx = static_cast<size_t>(w.window);
  if (idx >= results_.size()) {
    ++errors_;
    w.busy = false;
    return;
  }
  v1::WorkerToCoordinator& r = results_[idx];
  r.mutable_result()->set_job_id(w.job_id);
  r.mutable_result()->set_attempt(w.attempt);
  r.mutable_result()->set_compute_seconds(Seconds(now - w.started).count());
  Send(e.worker, r);
  Account(w, now);
  w.busy = false;
  completed_.fetch_add(1);
}

void Simulation::Submitter(const std::string& endpoint) {
  zmq::context_t ctx;
  transport::ClientOptions co;
  co.endpoint = endpoint;
  co.timeout_ms = 60000;
  auto client = transport::CoordinatorClient::Connect(ctx, co);
  if (!client.ok()) {
    std::lock_guard<std::mutex> lock(mu_);
    submit_error_ = client.status().ToString();
    return;
  }
  const int64_t per_job = static_cast<int64_t>(results_.size());
  while (!done_) {
    // Reserve one job's windows, or wait while 2 N + one song's windows are out.
    const int64_t outstanding = submitted_.load() * per_job - completed_.load();
    if (outstanding >= 2 * n_ + per_job) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      continue;
    }
    submitted_.fetch_add(1);
    v1::ClientRequest req;
    *req.mutable_submit()->mutable_spec() = MakeSpec(FeaturesPath(f_));
    auto reply = (*client)->Call(req);
    if (!reply.ok()) {
      std::lock_guard<std::mutex> lock(mu_);
      submit_error_ = reply.status().ToString();
      return;
    }
    std::lock_guard<std::mutex> lock(mu_);
    newest_job_ = reply->submit().job_id();
  }
}

void Simulation::StatusProbe(const std::string& endpoint) {
  zmq::context_t ctx;
  transport::ClientOptions co;
  co.endpoint = endpoint;
  auto client = transport::CoordinatorClient::Connect(ctx, co);
  if (!client.ok()) return;
  while (!done_) {
    std::this_thread::sleep_for(std::chrono::milliseconds(kStatusPeriodMs));
    std::string job;
    {
      std::lock_guard<std::mutex> lock(mu_);
      job = newest_job_;
    }
    if (job.empty()) continue;
    v1::ClientRequest req;
    req.mutable_status()->set_job_id(job);
    const auto t0 = Clock::now();
    auto reply = (*client)->Call(req);
    const double ms = Seconds(Clock::now() - t0).count() * 1e3;
    if (!measuring_) continue;
    std::lock_guard<std::mutex> lock(mu_);
    if (reply.ok())
      status_ms_.push_back(ms);
    else
      ++status_errors_;
  }
}

StatusOr<RunResult> Simulation::Run(const std::string& self_exe) {
  const std::string store =
      (f_.store_dir.empty() ? f_.dir : f_.store_dir) + "/jobs-" + std::to_string(n_) + ".db";
  for (const char* suffix : {"", "-wal", "-shm", ".lock"}) std::remove((store + suffix).c_str());
  int ready_pipe[2], stop_pipe[2];
  if (pipe(ready_pipe) != 0 || pipe(stop_pipe) != 0) return InternalError("pipe");
  const std::string ready_fd = std::to_string(ready_pipe[1]);
  char dur[32], seg[32], spd[32], gms[32], gth[32], frm[32];
  std::snprintf(seg, sizeof seg, "%g", f_.segment_s);
  std::snprintf(spd, sizeof spd, "%g", f_.speedup);
  std::snprintf(gms, sizeof gms, "%g", f_.global_ms);
  std::snprintf(gth, sizeof gth, "%d", f_.global_threads);
  std::snprintf(frm, sizeof frm, "%d", f_.frames);
  std::snprintf(dur, sizeof dur, "%s", ready_fd.c_str());
  const pid_t pid = fork();
  if (pid < 0) return InternalError("fork");
  if (pid == 0) {
    dup2(stop_pipe[0], STDIN_FILENO);
    close(stop_pipe[1]);
    close(ready_pipe[0]);
    execl(self_exe.c_str(), self_exe.c_str(), "--coordinator-child", dur, "--store", store.c_str(),
          "--dir", f_.dir.c_str(), "--segment-s", seg, "--speedup", spd, "--global-ms", gms,
          "--global-threads", gth, "--frames", frm, static_cast<char*>(nullptr));
    _exit(127);
  }
  close(ready_pipe[1]);
  close(stop_pipe[0]);
  std::string line;
  char c;
  while (read(ready_pipe[0], &c, 1) == 1 && c != '\n') line.push_back(c);
  close(ready_pipe[0]);
  std::istringstream ready(line);
  std::string worker_ep, client_ep;
  ready >> worker_ep >> client_ep >> model_hash_;
  std::getline(ready, numerics_);
  if (!numerics_.empty() && numerics_[0] == ' ') numerics_.erase(0, 1);
  if (client_ep.empty()) {
    close(stop_pipe[1]);
    waitpid(pid, nullptr, 0);
    return InternalError("the coordinator child did not start");
  }

  context_.set(zmq::ctxopt::max_sockets, kZmqMaxSockets);
  context_.set(zmq::ctxopt::io_threads, 2);
  workers_.reserve(static_cast<size_t>(n_));
  const auto interval = std::chrono::milliseconds(transport::kDefaultHeartbeatMs);
  for (int i = 0; i < n_; ++i) {
    workers_.push_back(
        {zmq::socket_t(context_, zmq::socket_type::dealer), {}, false, 0, {}, {}, 0, 0});
    zmq::socket_t& s = workers_.back().socket;
    s.set(zmq::sockopt::linger, 0);
    s.set(zmq::sockopt::maxmsgsize,
          static_cast<int64_t>(kMaxBytes) + transport::kZmqMaxMsgSlackBytes);
    s.connect(worker_ep);
    Ready(i);
    // Heartbeats spread over one interval.
    events_.push({Clock::now() + interval * (i + 1) / n_, i, true, 0});
  }
  std::vector<std::thread> submitters;
  for (int k = 0; k < f_.clients; ++k) submitters.emplace_back([&] { Submitter(client_ep); });
  std::thread prober([&] { StatusProbe(client_ep); });

  const double seg_s = f_.segment_s / f_.speedup;
  const double warmup = f_.warmup_s >= 0 ? f_.warmup_s : seg_s;
  const double duration = f_.duration_s > 0 ? f_.duration_s : 3 * seg_s;
  const auto t0 = Clock::now();
  auto place_window = [&](Clock::time_point ramped) {
    window_start_ = ramped + std::chrono::duration_cast<Clock::duration>(Seconds(warmup));
    window_end_ = window_start_ + std::chrono::duration_cast<Clock::duration>(Seconds(duration));
  };
  // The window starts `warmup` after every worker got its first segment (the ramp: READYs,
  // the first 2 N windows submitted and planned), or after kMaxRamp at the latest.
  place_window(t0 + kMaxRamp);
  bool ramped = false;
  double cpu0 = 0, sim_cpu0 = 0;
  std::map<std::string, double> threads0;
  bool started = false;
  std::vector<zmq::pollitem_t> items(static_cast<size_t>(n_));
  for (int i = 0; i < n_; ++i) {
    items[static_cast<size_t>(i)] = {workers_[static_cast<size_t>(i)].socket.handle(), 0,
                                     ZMQ_POLLIN, 0};
  }
  v1::CoordinatorToWorker msg;
  // At most one poll of the N sockets per tick (zmq_poll is O(N)): a message or a timer waits
  // up to one tick, counted as idle worker time (so the efficiency errs low).
  const auto tick = std::chrono::microseconds(static_cast<int64_t>(f_.tick_ms * 1000));
  auto last_poll = Clock::now() - tick;
  for (;;) {
    if (Clock::now() - last_poll < tick) std::this_thread::sleep_until(last_poll + tick);
    auto now = Clock::now();
    last_poll = now;
    if (!ramped && ever_busy_ == n_) {
      ramped = true;
      ramp_s_ = Seconds(now - t0).count();
      place_window(now);
    }
    if (!started && now >= window_start_) {
      started = true;
      cpu0 = ProcCpuSeconds(pid);
      threads0 = ThreadCpuSeconds(pid);
      sim_cpu0 = ProcCpuSeconds(getpid());
      measuring_ = true;
    }
    if (now >= window_end_) break;
    auto until = std::min(window_end_, started ? window_end_ : window_start_);
    if (!events_.empty()) until = std::min(until, events_.top().due);
    const auto wait = std::max<int64_t>(
        0, std::chrono::duration_cast<std::chrono::milliseconds>(until - now).count());
    zmq::poll(items.data(), items.size(), std::chrono::milliseconds(wait));
    now = Clock::now();
    for (int i = 0; i < n_; ++i) {
      if (!(items[static_cast<size_t>(i)].revents & ZMQ_POLLIN)) continue;
      for (;;) {
        auto env =
            transport::ReceiveEnvelope(workers_[static_cast<size_t>(i)].socket, false, kMaxBytes);
        if (!env.ok()) {
          if (env.status().code() != StatusCode::kUnavailable) ++errors_;
          break;
        }
        if (!transport::ParseEnvelopeBody(env->body, &msg, "coordinator").ok()) {
          ++errors_;
          continue;
        }
        OnMessage(i, msg, now);
      }
    }
    while (!events_.empty() && events_.top().due <= now) {
      const Event e = events_.top();
      events_.pop();
      Fire(e, now);
    }
  }
  const double cpu1 = ProcCpuSeconds(pid);
  const double server_cpu = BusiestThreadSeconds(threads0, ThreadCpuSeconds(pid));
  const double sim_cpu = ProcCpuSeconds(getpid()) - sim_cpu0;
  measuring_ = false;
  for (const SimWorker& w : workers_) {
    if (w.busy) Account(w, window_end_);
  }
  RunResult r;
  r.workers = n_;
  r.load = LoadAverage();
  r.rss_mb = ProcStatusMb(pid, "VmRSS:");
  r.hwm_mb = ProcStatusMb(pid, "VmHWM:");
  done_ = true;
  for (std::thread& t : submitters) t.join();
  prober.join();
  workers_.clear();
  close(stop_pipe[1]);
  int wstatus = 0;
  waitpid(pid, &wstatus, 0);
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!submit_error_.empty()) return UnavailableError("submitter: " + submit_error_);
    r.status_p50_ms = Percentile(status_ms_, 0.50);
    r.status_p99_ms = Percentile(status_ms_, 0.99);
    r.status_calls = static_cast<int64_t>(status_ms_.size());
    r.status_errors = status_errors_;
  }
  r.seg_per_s = busy_seconds_ / seg_s / duration;
  r.efficiency = r.seg_per_s / (n_ / seg_s);
  r.cpu_share = (cpu1 - cpu0) / duration;
  r.cpu_ms_per_segment = r.seg_per_s > 0 ? (cpu1 - cpu0) / (r.seg_per_s * duration) * 1e3 : 0;
  r.server_ms_per_segment = r.seg_per_s > 0 ? server_cpu / (r.seg_per_s * duration) * 1e3 : 0;
  r.server_share = server_cpu / duration;
  r.sim_share = sim_cpu / duration;
  r.ramp_s = ramp_s_;
  r.disconnects = disconnects_;
  r.errors = errors_;
  for (const char* suffix : {"", "-wal", "-shm", ".lock"}) std::remove((store + suffix).c_str());
  return r;
}

// ---- set-up and main -------------------------------------------------------------------------

Status Prepare(const Flags& f) {
  LODGE_RETURN_IF_ERROR(MakeDirectories(f.dir));
  LODGE_RETURN_IF_ERROR(
      bundle::WriteRandomBundle(BundlePath(f), bundle::PresetConfig(bundle::Preset::kTiny), 1));
  std::vector<float> feats(static_cast<size_t>(f.frames) * 35);
  for (size_t i = 0; i < feats.size(); ++i)
    feats[i] = static_cast<float>(std::sin(0.01 * static_cast<double>(i)));
  const auto npy = SerializeNpy(MakeNpyFloat32({f.frames, 35}, feats.data()));
  return WriteFileAtomically(FeaturesPath(f), npy.data(), npy.size());
}

// The real result of every window of the song (RunSegment of the tiny model).
StatusOr<std::vector<v1::WorkerToCoordinator>> PrecomputeResults(const Flags& f) {
  LODGE_ASSIGN_OR_RETURN(auto model, pipeline::LodgeModel::Load(BundlePath(f)));
  coordinator::PipelineBackend backend(model, 1);
  LODGE_ASSIGN_OR_RETURN(coordinator::PlannedJob plan, RealPlan(backend, FeaturesPath(f)));
  std::vector<v1::WorkerToCoordinator> out;
  auto ws = pipeline::MakeSegmentWorkspace(*model);
  for (size_t i = 0; i < plan.tasks.size(); ++i) {
    LODGE_ASSIGN_OR_RETURN(pipeline::SegmentJob job, transport::SegmentJobFromProto(plan.tasks[i]));
    LODGE_ASSIGN_OR_RETURN(pipeline::SegmentResult res,
                           pipeline::RunSegment(*model, job, ws.get()));
    v1::WorkerToCoordinator msg;
    msg.mutable_result()->set_window_index(static_cast<int>(i));
    transport::SegmentResultToProto(res, plan.tasks[i].nfeats(),
                                    msg.mutable_result()->mutable_motion(), nullptr);
    out.push_back(std::move(msg));
  }
  return out;
}

StatusOr<Flags> ParseFlags(int argc, char** argv, int* child_fd, std::string* store) {
  Flags f;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) return InvalidArgumentError("flag " + a + " needs a value");
    const std::string v = argv[++i];
    auto num = [&](double lo) -> StatusOr<double> {
      char* end = nullptr;
      const double d = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(d >= lo)) {
        return InvalidArgumentError("flag " + a + ": '" + v +
                                    "' is not a number >= " + std::to_string(lo));
      }
      return d;
    };
    if (a == "--workers") {
      f.workers.clear();
      std::stringstream ss(v);
      std::string item;
      while (std::getline(ss, item, ',')) {
        const int n = std::atoi(item.c_str());
        if (n < 1 || n > 10000)
          return InvalidArgumentError("--workers: '" + item + "' is not in [1, 10000]");
        f.workers.push_back(n);
      }
    } else if (a == "--segment-s") {
      LODGE_ASSIGN_OR_RETURN(f.segment_s, num(1e-3));
    } else if (a == "--speedup") {
      LODGE_ASSIGN_OR_RETURN(f.speedup, num(1e-3));
    } else if (a == "--duration-s") {
      LODGE_ASSIGN_OR_RETURN(f.duration_s, num(1e-3));
    } else if (a == "--warmup-s") {
      LODGE_ASSIGN_OR_RETURN(f.warmup_s, num(0));
    } else if (a == "--global-ms") {
      LODGE_ASSIGN_OR_RETURN(f.global_ms, num(0));
    } else if (a == "--global-threads") {
      LODGE_ASSIGN_OR_RETURN(double d, num(1));
      f.global_threads = static_cast<int>(d);
    } else if (a == "--frames") {
      LODGE_ASSIGN_OR_RETURN(double d, num(256));
      f.frames = static_cast<int>(d);
    } else if (a == "--jitter") {
      LODGE_ASSIGN_OR_RETURN(f.jitter, num(0));
      if (f.jitter >= 1) return InvalidArgumentError("--jitter must be < 1");
    } else if (a == "--clients") {
      LODGE_ASSIGN_OR_RETURN(double d, num(1));
      f.clients = static_cast<int>(d);
    } else if (a == "--tick-ms") {
      LODGE_ASSIGN_OR_RETURN(f.tick_ms, num(0));
    } else if (a == "--dir") {
      f.dir = v;
    } else if (a == "--store-dir") {
      f.store_dir = v;
    } else if (a == "--coordinator-child") {
      *child_fd = std::atoi(v.c_str());
    } else if (a == "--store") {
      *store = v;
    } else {
      return InvalidArgumentError("unknown flag " + a);
    }
  }
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  int child_fd = -1;
  std::string store;
  auto flags = ParseFlags(argc, argv, &child_fd, &store);
  if (!flags.ok()) return Fail(flags.status());
  if (child_fd >= 0) return CoordinatorChild(*flags, child_fd, store);
  const Flags& f = *flags;
  if (Status st = Prepare(f); !st.ok()) return Fail(st);
  auto results = PrecomputeResults(f);
  if (!results.ok()) return Fail(results.status());
  char self[4096];
  const ssize_t len = readlink("/proc/self/exe", self, sizeof self - 1);
  if (len <= 0) return Fail(InternalError("readlink /proc/self/exe"));
  self[len] = '\0';
  std::printf(
      "segment %.3f s simulated (%.2f s / speedup %g), %zu windows per song, global stage "
      "%.0f ms on %d thread(s)\n",
      f.segment_s / f.speedup, f.segment_s, f.speedup, results->size(), f.global_ms / f.speedup,
      f.global_threads);
  std::printf(
      "| N | segments/s | ideal | efficiency | coord CPU | coord CPU ms/seg | server thread "
      "CPU, ms/seg | RSS MB (peak) | status p50 / p99 ms | simulator CPU | ramp s | load avg |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  std::fflush(stdout);
  for (int n : f.workers) {
    Simulation sim(f, n, *results);
    auto r = sim.Run(self);
    if (!r.ok()) return Fail(r.status());
    const double ideal = n / (f.segment_s / f.speedup);
    std::printf(
        "| %d | %.2f | %.2f | %.1f %% | %.1f %% | %.2f | %.1f %%, %.2f | %.0f (%.0f) | "
        "%.1f / %.1f | %.0f %% | %.1f | %s |\n",
        n, r->seg_per_s, ideal, 100 * r->efficiency, 100 * r->cpu_share, r->cpu_ms_per_segment,
        100 * r->server_share, r->server_ms_per_segment, r->rss_mb, r->hwm_mb, r->status_p50_ms,
        r->status_p99_ms, 100 * r->sim_share, r->ramp_s, r->load.c_str());
    if (r->disconnects || r->errors || r->status_errors) {
      std::printf("  (N=%d: %lld disconnects, %lld errors, %lld failed status calls of %lld)\n", n,
                  static_cast<long long>(r->disconnects), static_cast<long long>(r->errors),
                  static_cast<long long>(r->status_errors),
                  static_cast<long long>(r->status_calls));
    }
    std::fflush(stdout);
  }
  return 0;
}
