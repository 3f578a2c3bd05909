// The fault suite (label faults; issue 11): hostile inputs, peers and faults against real
// coordinator and worker processes (the fake pipeline's product command lines) or, where a
// test must steer a thread, a real-socket cluster in one process (cluster_harness.h). Each
// case ends byte-identical to the fault-free run, or FAILED with a clear reason, and the
// coordinator keeps serving. No sleeps: waits are on stdout lines, process exits and watches.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <future>
#include <zmq_addon.hpp>

#include "common/base/file_util.h"
#include "common/base/npy.h"
#include "common/transport/client.h"
#include "common/transport/envelope.h"
#include "common/transport/protocol.h"
#include "common/transport/tensor_convert.h"
#include "lodge/v1/worker.pb.h"
#include "tests/cluster/cluster_harness.h"
#include "tests/cluster/fake_pipeline.h"
#include "tests/cluster/log_capture.h"
#include "tests/cluster/process_cluster.h"
#include "tests/util/test_util.h"

namespace lodge::testing {
namespace {

constexpr int kExitMs = 10000;

// A worker that speaks the protocol but lies: READY, then whatever the test sends.
class RogueWorker {
 public:
  RogueWorker(zmq::context_t& ctx, const std::string& endpoint, int capacity = 1)
      : socket_(ctx, zmq::socket_type::dealer) {
    socket_.set(zmq::sockopt::linger, 0);
    socket_.connect(endpoint);
    v1::WorkerToCoordinator ready;
    ready.mutable_ready()->set_protocol_version(transport::kProtocolVersion);
    ready.mutable_ready()->set_model_hash(kFakeHash);
    ready.mutable_ready()->set_capacity(capacity);
    ready.mutable_ready()->set_threads(1);
    ready.mutable_ready()->set_name("rogue");
    // A forger claims the honest fake workers' numerics, so the job's numerics pin lets it in.
    ready.mutable_ready()->set_numerics(FakeExecutor(kFakeHash).numerics_value);
    Send(ready);
  }
  void Send(const v1::WorkerToCoordinator& msg) {
    EXPECT_TRUE(
        transport::SendEnvelope(socket_, nullptr, msg, transport::kDefaultMaxMessageBytes).ok());
  }
  // The next message from the coordinator, or nullopt after timeout_ms.
  std::optional<v1::CoordinatorToWorker> Next(int timeout_ms) {
    zmq::pollitem_t item{socket_.handle(), 0, ZMQ_POLLIN, 0};
    if (zmq::poll(&item, 1, std::chrono::milliseconds(timeout_ms)) <= 0) return std::nullopt;
    auto env = transport::ReceiveEnvelope(socket_, false, transport::kDefaultMaxMessageBytes);
    if (!env.ok()) return std::nullopt;
    v1::CoordinatorToWorker msg;
    if (!msg.ParseFromString(env->body)) return std::nullopt;
    return msg;
  }
  // Reads until a DISCONNECT (true) or timeout; counts the segments and keeps the errors.
  bool UntilDisconnect(int timeout_ms, int* segments, std::string* errors) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (std::chrono::steady_clock::now() < deadline) {
      auto m = Next(100);
      if (!m) continue;
      if (m->has_segment()) ++*segments;
      if (m->has_error()) *errors += m->error().message() + "\n";
      if (m->has_disconnect()) return true;
    }
    return false;
  }

 private:
  zmq::socket_t socket_;
};

// Waits (watch) until the job is in `state` or terminal; returns its state.
v1::JobState WaitState(transport::CoordinatorClient& client, const std::string& job,
                       v1::JobState state) {
  v1::JobInfo info;
  info.set_windows_done(-1);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (std::chrono::steady_clock::now() < deadline) {
    v1::ClientRequest req;
    req.mutable_status()->set_job_id(job);
    req.mutable_status()->set_wait_ms(1000);
    req.mutable_status()->set_known_state(info.state());
    req.mutable_status()->set_known_windows_done(info.windows_done());
    auto reply = client.Call(req);
    if (!reply.ok()) break;
    info = reply->status().job();
    if (info.state() == state || info.state() >= v1::JOB_SUCCEEDED) break;
  }
  return info.state();
}

std::string Submit(transport::CoordinatorClient& client, const v1::JobSpec& spec) {
  v1::ClientRequest req;
  *req.mutable_submit()->mutable_spec() = spec;
  auto reply = client.Call(req);
  EXPECT_TRUE(reply.ok()) << reply.status().ToString();
  EXPECT_FALSE(reply.ok() && reply->has_error() && reply->error().code() != v1::OK)
      << reply->DebugString();
  return reply.ok() ? reply->submit().job_id() : std::string();
}

class FaultTest : public ProcessClusterTest {
 protected:
  v1::ClientRequest SubmitPath(const std::string& path) {
    v1::ClientRequest req;
    v1::JobSpec spec = SubmittedSpec();
    spec.clear_features_npy();
    spec.set_features_path(path);
    *req.mutable_submit()->mutable_spec() = spec;
    return req;
  }
  // Submits to a coordinator whose global stage kills it (LODGE_FAKE_PLAN_KILL): the reply may
  // never come, so the job id is read from the store once the process is gone.
  std::string SubmitToDoomedCoordinator(const Endpoints& ep, const v1::ClientRequest& req,
                                        Subprocess& c) {
    (void)Call(ep, req, 500);
    EXPECT_EQ(c.Wait(kExitMs), 128 + SIGKILL);
    auto store = coordinator::JobStore::Open(store_);
    EXPECT_TRUE(store.ok()) << store.status().ToString();
    if (!store.ok()) return "";
    auto jobs = (*store)->LoadJobs(false);
    EXPECT_TRUE(jobs.ok() && jobs->size() == 1u);
    return jobs.ok() && jobs->size() == 1u ? (*jobs)[0].id : std::string();
  }
  // A fault-free job on the same coordinator still ends byte-identical: it keeps serving.
  void ExpectStillServing(const Endpoints& ep) {
    const std::string job = SubmitSong(ep);
    auto info = WaitTerminal(ep, job);
    ASSERT_TRUE(info.ok()) << info.status().ToString();
    ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
    ExpectOutputMatchesSingleProcessRun(*info);
  }
};

// Defect 1: `truncate -s 1T huge.npy; lodge submit --shared-path huge.npy` made ReadFileBytes
// allocate 1 TiB on the background thread; the bad_alloc aborted the coordinator.
TEST_F(FaultTest, TerabyteSparseSharedPathIsRefusedBeforeAnyRead) {
  const std::string huge = dir_ + "/huge.npy";
  {
    UniqueFd fd(::open(huge.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644));
    ASSERT_GE(fd.get(), 0);
    ASSERT_EQ(::ftruncate(fd.get(), off_t{1} << 40), 0);
  }
  Endpoints ep;
  auto coordinator = StartCoordinator(&ep, "1");
  auto worker = StartWorker(ep, "w");
  auto reply = Call(ep, SubmitPath(huge));
  EXPECT_EQ(reply.status().code(), StatusCode::kResourceExhausted) << reply.status().ToString();
  EXPECT_NE(reply.status().message().find(huge + " is 1099511627776 bytes, over the limit"),
            std::string::npos)
      << reply.status().ToString();
  ExpectStillServing(ep);
  coordinator->Signal(SIGTERM);
  EXPECT_EQ(coordinator->Wait(kExitMs), 0);
}

// Defect 1: an exception in the global stage (here bad_alloc) fails that job with the reason,
// is not planned again after a restart, and the coordinator keeps serving.
TEST(FaultInProcessTest, GlobalStageThatThrowsFailsItsJobOnceAndIsNotPlannedAgain) {
  InProcessCluster cluster;
  std::atomic<int> plans{0};
  cluster.backend().on_plan = [&](const v1::JobSpec& spec) {
    ++plans;
    if (spec.song() == "bad") throw std::bad_alloc();
  };
  ASSERT_TRUE(cluster.StartCoordinator().ok());
  cluster.AddWorker();
  ASSERT_TRUE(cluster.StartWorkers().ok());
  auto client = cluster.Client();
  ASSERT_NE(client, nullptr);
  auto submit = [&](const std::string& song) {
    v1::ClientRequest req;
    *req.mutable_submit()->mutable_spec() = FakeSpec(song, 2 * kFakeFrames, 5);
    auto reply = client->Call(req);
    EXPECT_TRUE(reply.ok()) << reply.status().ToString();
    return reply.ok() ? reply->submit().job_id() : std::string();
  };
  const std::string bad = submit("bad");
  auto info = cluster.WaitTerminal(*client, bad);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_EQ(info->state(), v1::JOB_FAILED);
  EXPECT_EQ(info->error().code(), v1::RESOURCE_EXHAUSTED);
  EXPECT_NE(info->error().message().find("out of memory"), std::string::npos)
      << info->error().message();
  const std::string good = submit("good");
  info = cluster.WaitTerminal(*client, good);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
  ASSERT_TRUE(cluster.RestartCoordinator().ok());
  client = cluster.Client();
  ASSERT_NE(client, nullptr);
  v1::ClientRequest req;
  req.mutable_status()->set_job_id(bad);
  auto reply = client->Call(req);
  ASSERT_TRUE(reply.ok()) << reply.status().ToString();
  EXPECT_EQ(reply->status().job().state(), v1::JOB_FAILED);
  EXPECT_EQ(plans.load(), 2) << "a failed job's global stage ran again after the restart";
}

// Defect 1: a coordinator killed during a job's global stage (what a kill for memory does)
// must not plan it again on every restart forever: after max_plan_attempts (3) starts the job
// is FAILED at start-up with the reason, and the coordinator serves.
TEST_F(FaultTest, CoordinatorKilledInGlobalStageFailsTheJobInsteadOfACrashLoop) {
  Endpoints ep;
  std::string job;
  for (int start = 1; start <= 3; ++start) {
    // After the first start the global stage (of the recovered job) may kill it before it
    // prints LISTENING.
    auto c = StartCoordinator(&ep, "kill" + std::to_string(start), {}, {"LODGE_FAKE_PLAN_KILL=1"},
                              /*expect_listening=*/start == 1);
    if (start == 1) {
      v1::ClientRequest req;
      *req.mutable_submit()->mutable_spec() = SubmittedSpec();
      job = SubmitToDoomedCoordinator(ep, req, *c);
      ASSERT_FALSE(job.empty());
    } else {
      EXPECT_EQ(c->Wait(kExitMs), 128 + SIGKILL) << "start " << start;
    }
  }
  auto c = StartCoordinator(&ep, "after");
  auto info = WaitTerminal(ep, job);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_EQ(info->state(), v1::JOB_FAILED);
  EXPECT_NE(info->error().message().find("the global stage was started 3 times and never ended"),
            std::string::npos)
      << info->error().message();
  auto worker = StartWorker(ep, "w");
  ExpectStillServing(ep);
  c->Signal(SIGTERM);
  EXPECT_EQ(c->Wait(kExitMs), 0);
}

// Defect 2: a FIFO as the shared path blocked the single background thread in open(): every
// later job stayed QUEUED and SIGTERM hung.
TEST_F(FaultTest, FifoSharedPathIsRefusedAndBlocksNothing) {
  const std::string fifo = dir_ + "/fifo.npy";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  Endpoints ep;
  auto coordinator = StartCoordinator(&ep, "1");
  auto worker = StartWorker(ep, "w");
  auto reply = Call(ep, SubmitPath(fifo));
  EXPECT_EQ(reply.status().code(), StatusCode::kInvalidArgument) << reply.status().ToString();
  EXPECT_NE(reply.status().message().find(fifo + " is not a regular file"), std::string::npos)
      << reply.status().ToString();
  ExpectStillServing(ep);
  coordinator->Signal(SIGTERM);
  EXPECT_EQ(coordinator->Wait(kExitMs), 0);
}

// Defect 2: a path that is a regular file at submit and a FIFO by the time the global stage
// reads it fails that job only (non-blocking open + fstat on the opened descriptor).
TEST_F(FaultTest, SharedPathSwappedForAFifoAfterSubmitFailsThatJobOnly) {
  const std::string path = dir_ + "/swapped.npy";
  ASSERT_TRUE(WriteFileAtomically(path, *ReadFileString(song_)).ok());
  Endpoints ep;
  // No worker yet, one planner thread: the swap happens before the job's stage reads it?
  // Not guaranteed, so the FIFO is put in place before the coordinator starts planning: the
  // job is submitted to a coordinator that is then killed, and replanned by the next one.
  auto c1 = StartCoordinator(&ep, "1", {}, {"LODGE_FAKE_PLAN_KILL=1"});
  const std::string job = SubmitToDoomedCoordinator(ep, SubmitPath(path), *c1);
  ASSERT_FALSE(job.empty());
  ASSERT_EQ(::unlink(path.c_str()), 0);
  ASSERT_EQ(::mkfifo(path.c_str(), 0600), 0);
  auto c2 = StartCoordinator(&ep, "2");
  auto info = WaitTerminal(ep, job);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_EQ(info->state(), v1::JOB_FAILED);
  EXPECT_NE(info->error().message().find(path + " is not a regular file"), std::string::npos)
      << info->error().message();
  auto worker = StartWorker(ep, "w");
  ExpectStillServing(ep);
  c2->Signal(SIGTERM);
  EXPECT_EQ(c2->Wait(kExitMs), 0);
}

// Defect 3: two coordinator restarts and one worker kill gave "window 3 failed after 3
// attempt(s)": restarts were counted against the retry budget (proto/README.md §5.5: they
// are not).
TEST_F(FaultTest, CoordinatorRestartsDoNotUseUpTheRetryBudget) {
  Endpoints ep;
  auto c = StartCoordinator(&ep, "1");
  auto a = StartWorker(ep, "a", /*block_window=*/3);
  const std::string job = SubmitSong(ep);
  for (int attempt = 1; attempt <= 3; ++attempt) {
    // Capacity 1: windows 0-2 are done before window 3 is dispatched.
    ASSERT_TRUE(
        a->ReadLineStartingWith("STARTED " + job + " 3 " + std::to_string(attempt), kStartMs))
        << a->output();
    if (attempt == 3) break;
    c->Signal(SIGKILL);
    EXPECT_EQ(c->Wait(kExitMs), 128 + SIGKILL);
    Endpoints same = ep;
    c = StartCoordinator(&same, std::to_string(attempt + 1));  // same store and endpoints
  }
  a->Signal(SIGKILL);  // the one failure that counts
  EXPECT_EQ(a->Wait(kExitMs), 128 + SIGKILL);
  auto b = StartWorker(ep, "b");
  auto info = WaitTerminal(ep, job);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
  ExpectOutputMatchesSingleProcessRun(*info);
  std::vector<std::string> outcomes;
  for (const auto& at : Attempts(job)) {
    if (at.idx == 3) outcomes.push_back(at.outcome);
  }
  EXPECT_EQ(outcomes, (std::vector<std::string>{"interrupted", "interrupted", "lost", "ok"}));
}

// Defect 3: a stall of the coordinator itself (SIGSTOP past the heartbeat timeout) was
// blamed on the workers: with --max-attempts 1 the job FAILED. The worker gives up on the
// silent coordinator (its blocked segment prints CANCELLED) before the coordinator resumes.
TEST_F(FaultTest, CoordinatorStallPastTheHeartbeatTimeoutBlamesNoWorker) {
  Endpoints ep;
  auto c = StartCoordinator(&ep, "1", {"--max-attempts", "1"});
  auto a = StartWorker(ep, "a", /*block_window=*/1, "model-a", {"LODGE_FAKE_BLOCK_FIRST_ONLY=1"});
  const std::string job = SubmitSong(ep);
  ASSERT_TRUE(a->ReadLineStartingWith("STARTED " + job + " 1 1", kStartMs)) << a->output();
  c->Signal(SIGSTOP);
  ASSERT_TRUE(a->ReadLineStartingWith("CANCELLED " + job + " 1 1", kStartMs)) << a->output();
  c->Signal(SIGCONT);
  auto info = WaitTerminal(ep, job);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
  ExpectOutputMatchesSingleProcessRun(*info);
  for (const auto& at : Attempts(job)) {
    EXPECT_TRUE(at.outcome == "ok" || at.outcome == "interrupted")
        << "window " << at.idx << " attempt " << at.attempt << ": " << at.outcome << " "
        << at.reason;
  }
}

// Defect 5: two coordinators on one --store both resumed the same job and computed its
// windows twice. The second now refuses to start, naming the store and the holder.
TEST_F(FaultTest, SecondCoordinatorOnTheSameStoreRefusesToStart) {
  Endpoints ep;
  auto c1 = StartCoordinator(&ep, "1");
  Endpoints other;
  auto c2 = StartCoordinator(&other, "2", {}, {}, /*expect_listening=*/false);
  EXPECT_EQ(c2->Wait(kExitMs), 1);
  EXPECT_EQ(c2->output().find("LISTENING"), std::string::npos) << c2->output();
  const std::string err = FileText(dir_ + "/coordinator-2.log");
  EXPECT_NE(err.find("job store " + store_ + " is in use by another coordinator (pid " +
                     std::to_string(c1->pid()) + ", lock " + store_ + ".lock)"),
            std::string::npos)
      << err;
  auto worker = StartWorker(ep, "w");
  ExpectStillServing(ep);
  c1->Signal(SIGKILL);  // the kernel drops the lock: a restart after kill -9 is not blocked
  EXPECT_EQ(c1->Wait(kExitMs), 128 + SIGKILL);
  auto c3 = StartCoordinator(&ep, "3");
  c3->Signal(SIGTERM);
  EXPECT_EQ(c3->Wait(kExitMs), 0);
}

// The invalid feature files of defect 9, each with the message `lodge generate` gives.
struct BadFeatures {
  std::string name;
  NpyArray npy;
  std::vector<std::string> flags;
  std::string message;
  StatusCode code;
  // `lodge submit`: 2 (usage) for INVALID_ARGUMENT, else 1.
  int exit_code() const { return code == StatusCode::kInvalidArgument ? 2 : 1; }
};

std::vector<BadFeatures> BadFeatureCases(const std::string& dir) {
  auto floats = [](int frames, int dims, float value) {
    std::vector<float> v(static_cast<size_t>(frames) * dims, 0.25f);
    v[v.size() / 2] = value;
    return MakeNpyFloat32({frames, dims}, v.data());
  };
  NpyArray int32;
  int32.dtype = NpyDtype::kInt32;
  int32.shape = {kSongFrames, 35};
  int32.bytes.assign(static_cast<size_t>(kSongFrames) * 35 * 4, 0);
  const std::string keys = dir + "/far_keys.json";
  EXPECT_TRUE(
      WriteFileAtomically(keys, R"({"keyframes": [{"frame": 5000, "pose": "rest"}]})").ok());
  return {
      {"dims34",
       floats(kSongFrames, 34, 0.5f),
       {},
       "34 dims per frame, the model expects 35",
       StatusCode::kInvalidArgument},
      {"nan",
       floats(kSongFrames, 35, std::nanf("")),
       {},
       "is not finite",
       StatusCode::kInvalidArgument},
      {"int32", int32, {}, "expected float32 or float64", StatusCode::kInvalidArgument},
      {"short",
       floats(100, 35, 0.5f),
       {},
       "song has 100 feature frames",
       StatusCode::kFailedPrecondition},
      {"official600",
       floats(600, 35, 0.5f),
       {"--compat", "official"},
       "--compat official needs at least 1024",
       StatusCode::kFailedPrecondition},
      {"farkey",
       floats(kSongFrames, 35, 0.5f),
       {"--keyframes", keys},
       "frame 5000 is outside the song",
       StatusCode::kOutOfRange},
  };
}

// Defect 9: `lodge submit` accepted features `lodge generate` rejects, printed a job id with
// exit 0, and the job failed later. Now the client refuses them (nothing is queued)...
TEST_F(FaultTest, SubmitRefusesInvalidFeaturesOnTheClient) {
  Endpoints ep;
  auto c = StartCoordinator(&ep, "1");
  for (const BadFeatures& bad : BadFeatureCases(dir_)) {
    SCOPED_TRACE(bad.name);
    const std::string path = dir_ + "/" + bad.name + ".npy";
    ASSERT_TRUE(WriteNpy(path, bad.npy).ok());
    std::vector<std::string> args = {"submit", path, "--coordinator", ep.clients};
    args.insert(args.end(), bad.flags.begin(), bad.flags.end());
    auto [rc, err] = LodgeStderr(args);
    EXPECT_EQ(rc, bad.exit_code()) << err;
    EXPECT_NE(err.find("lodge submit: "), std::string::npos) << err;
    EXPECT_NE(err.find(bad.message), std::string::npos) << err;
  }
  auto [rc, out] = Lodge({"list", "--json", "--coordinator", ep.clients});
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("\"jobs\": []"), std::string::npos) << out;
}

// ... and the coordinator refuses them at submit time too (a client that skips the check):
// the product coordinator with a tiny random bundle, so the checks use the model's config.
TEST_F(FaultTest, ProductCoordinatorRefusesInvalidFeaturesAtSubmit) {
  const std::string bundle = dir_ + "/tiny.safetensors";
  auto [rc, out] = Lodge({"convert", "--random", "--preset", "tiny", "-o", bundle});
  ASSERT_EQ(rc, 0) << out;
  Subprocess c(
      {LODGE_COORDINATOR_BIN, "--model", bundle, "--workers-bind", "tcp://127.0.0.1:*",
       "--clients-bind", "tcp://127.0.0.1:*", "--store", store_, "--output-dir", dir_ + "/out"},
      dir_ + "/coordinator.log");
  auto line = c.ReadLineStartingWith("LISTENING ", 30000);
  ASSERT_TRUE(line.has_value());
  Endpoints ep;
  ep.clients = line->substr(line->find(" clients=") + 9);
  for (const BadFeatures& bad : BadFeatureCases(dir_)) {
    SCOPED_TRACE(bad.name);
    v1::JobSpec spec = SubmittedSpec();
    const auto bytes = SerializeNpy(bad.npy);
    spec.set_features_npy(std::string(bytes.begin(), bytes.end()));
    if (bad.flags.size() == 2 && bad.flags[0] == "--compat") spec.set_compat(bad.flags[1]);
    if (bad.flags.size() == 2 && bad.flags[0] == "--keyframes") {
      auto* k = spec.add_keyframes();
      k->set_frame(5000);
      k->set_source("far_keys.json keyframe #0");
      for (int d = 0; d < 139; ++d) k->add_pose(0.0f);
    }
    v1::ClientRequest req;
    *req.mutable_submit()->mutable_spec() = spec;
    auto reply = Call(ep, req);
    EXPECT_EQ(reply.status().code(), bad.code) << reply.status().ToString();
    EXPECT_NE(reply.status().message().find(bad.message), std::string::npos)
        << reply.status().ToString();
  }
  v1::ClientRequest list;
  list.mutable_list();
  auto reply = Call(ep, list);
  ASSERT_TRUE(reply.ok());
  EXPECT_EQ(reply->list().jobs_size(), 0) << "an invalid job was queued";
  c.Signal(SIGTERM);
  EXPECT_EQ(c.Wait(kExitMs), 0);
}

// Defect 11: a worker with the wrong model retried every second forever. A refusal that no
// reconnect can change ends the worker with a clear message.
TEST_F(FaultTest, WorkerWithTheWrongModelStopsWithTheReason) {
  Endpoints ep;
  auto c = StartCoordinator(&ep, "1");
  auto w = StartWorker(ep, "b", -1, "model-b");
  EXPECT_EQ(w->Wait(kExitMs), 1) << "the refused worker kept retrying";
  const std::string err = FileText(dir_ + "/worker-b.log");
  EXPECT_NE(err.find("refused this worker; not retrying"), std::string::npos) << err;
  EXPECT_NE(err.find("has model fake:model-b, the coordinator fake:model-a"), std::string::npos)
      << err;
}

// Defect 11: a worker refused by CURVE (its key not in --allow-workers) retried forever.
TEST_F(FaultTest, WorkerRefusedByCurveStopsWithTheReason) {
  for (const char* k : {"coord", "allowed", "stranger"}) {
    auto [rc, out] = Lodge({"keygen", "-o", dir_ + "/" + k});
    ASSERT_EQ(rc, 0) << out;
  }
  Endpoints ep;
  auto c = StartCoordinator(&ep, "1",
                            {"--curve-key", dir_ + "/coord.key", "--allow-workers",
                             dir_ + "/allowed.pub", "--allow-clients", dir_ + "/allowed.pub"});
  auto w = StartWorker(ep, "s", -1, "model-a", {},
                       {"--server-key", dir_ + "/coord.pub", "--key", dir_ + "/stranger.key"});
  EXPECT_EQ(w->Wait(kExitMs), 1) << "the refused worker kept retrying";
  const std::string err = FileText(dir_ + "/worker-s.log");
  EXPECT_NE(err.find("refused this worker: CURVE authentication refused (ZAP status 400)"),
            std::string::npos)
      << err;
  auto ok = StartWorker(ep, "a", -1, "model-a", {},
                        {"--server-key", dir_ + "/coord.pub", "--key", dir_ + "/allowed.key"});
  c->Signal(SIGTERM);
  EXPECT_EQ(c->Wait(kExitMs), 0);
  EXPECT_NE(FileText(dir_ + "/coordinator-1.log").find("rejected"), std::string::npos);
}

// Defect 12: `lodge keygen` overwrote an existing key pair, and the secret key file was 0644
// until its rename.
TEST_F(FaultTest, KeygenRefusesToOverwriteAndTheSecretKeyIsPrivate) {
  const std::string prefix = dir_ + "/node";
  auto [rc, out] = Lodge({"keygen", "-o", prefix});
  ASSERT_EQ(rc, 0) << out;
  const std::string first = FileText(prefix + ".key");
  struct stat st {};
  ASSERT_EQ(::stat((prefix + ".key").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  ASSERT_EQ(::stat((prefix + ".pub").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0644u);
  auto [rc2, err] = LodgeStderr({"keygen", "-o", prefix});
  EXPECT_EQ(rc2, 1);
  EXPECT_NE(
      err.find("lodge keygen: " + prefix + ".key exists; not overwritten (--force replaces it)"),
      std::string::npos)
      << err;
  EXPECT_EQ(FileText(prefix + ".key"), first);
  std::tie(rc, out) = Lodge({"keygen", "-o", prefix, "--force"});
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(FileText(prefix + ".key"), first);
  ASSERT_EQ(::stat((prefix + ".key").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
}

// Defect 12: a foreign SQLite file passed as --store was modified (WAL, lodge tables) before it
// was refused.
TEST_F(FaultTest, ForeignSqliteStoreIsRefusedUnmodified) {
  const std::string foreign = dir_ + "/foreign.db";
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(foreign.c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db, "CREATE TABLE invoices(id INTEGER); INSERT INTO invoices VALUES(7);",
                           nullptr, nullptr, nullptr),
              SQLITE_OK);
    sqlite3_close(db);
  }
  const std::string before = FileText(foreign);
  Endpoints ep;
  store_ = foreign;
  auto c = StartCoordinator(&ep, "1", {}, {}, /*expect_listening=*/false);
  EXPECT_EQ(c->Wait(kExitMs), 1);
  const std::string err = FileText(dir_ + "/coordinator-1.log");
  EXPECT_NE(err.find("--store " + foreign +
                     " is an SQLite database but not a lodge job store (tables: invoices); "
                     "it was not modified"),
            std::string::npos)
      << err;
  EXPECT_EQ(FileText(foreign), before);
  EXPECT_FALSE(std::filesystem::exists(foreign + "-wal"));
}

// Defect 12: non-CURVE peers and a wrong server key were refused silently; every rejection is
// logged (proto/README.md §8).
TEST_F(FaultTest, NonCurvePeerAndWrongServerKeyAreLoggedAsRejections) {
  for (const char* k : {"coord", "allowed", "stranger"}) {
    auto [rc, out] = Lodge({"keygen", "-o", dir_ + "/" + k});
    ASSERT_EQ(rc, 0) << out;
  }
  Endpoints ep;
  auto c = StartCoordinator(&ep, "1",
                            {"--curve-key", dir_ + "/coord.key", "--allow-workers",
                             dir_ + "/allowed.pub", "--allow-clients", dir_ + "/allowed.pub"});
  auto [rc, out] = Lodge({"list", "--coordinator", ep.clients, "--timeout-ms", "1000"});
  EXPECT_EQ(rc, 4) << out;  // kExitUnavailable: refused before the application
  std::tie(rc, out) =
      Lodge({"list", "--coordinator", ep.clients, "--timeout-ms", "1000", "--server-key",
             dir_ + "/stranger.pub", "--key", dir_ + "/allowed.key"});
  EXPECT_EQ(rc, 4) << out;
  c->Signal(SIGTERM);
  EXPECT_EQ(c->Wait(kExitMs), 0);
  const std::string log = FileText(dir_ + "/coordinator-1.log");
  // libzmq reports a NULL-mechanism peer as a failed handshake without detail, a wrong server
  // key as an undecryptable one; each is a logged rejection.
  const size_t plain = log.find("rejected client connection on ");
  ASSERT_NE(plain, std::string::npos) << log;
  EXPECT_NE(log.find("handshake failed", plain), std::string::npos) << log;
  EXPECT_NE(log.find("malformed or undecryptable handshake (a wrong server key?)"),
            std::string::npos)
      << log;
}

// Defect 12: after a restart an ended job's RETRIES and windows_done read 0.
TEST(FaultInProcessTest, EndedJobsKeepTheirCountsAcrossARestart) {
  InProcessCluster cluster;
  ASSERT_TRUE(cluster.StartCoordinator().ok());
  cluster.AddWorker()->fail_window = 2;  // retryable failures: FAILED after 3 attempts
  ASSERT_TRUE(cluster.StartWorkers().ok());
  auto client = cluster.Client();
  ASSERT_NE(client, nullptr);
  const std::string job = Submit(*client, FakeSpec("song", 4 * kFakeFrames, 1));
  auto before = cluster.WaitTerminal(*client, job);
  ASSERT_TRUE(before.ok()) << before.status().ToString();
  ASSERT_EQ(before->state(), v1::JOB_FAILED);
  // Window 2's three attempts; on a loaded machine a heartbeat gap (300 ms) may also evict the
  // worker once and add an attempt elsewhere, so at least 2 (flaked once as 3 under load).
  EXPECT_GE(before->retries(), 2);
  ASSERT_TRUE(cluster.RestartCoordinator().ok());
  client = cluster.Client();
  v1::ClientRequest req;
  req.mutable_status()->set_job_id(job);
  auto after = client->Call(req);
  ASSERT_TRUE(after.ok()) << after.status().ToString();
  EXPECT_EQ(after->status().job().state(), v1::JOB_FAILED);
  EXPECT_EQ(after->status().job().windows_done(), before->windows_done());
  EXPECT_EQ(after->status().job().windows_total(), 4);
  EXPECT_EQ(after->status().job().retries(), before->retries());
}

// Defect 12: one bad row in the store stopped the whole coordinator from starting. Now that
// job is FAILED (DATA_LOSS, with the reason) and the others resume.
TEST(FaultInProcessTest, OneBadRowInTheStoreFailsThatJobOnly) {
  InProcessCluster cluster;
  ASSERT_TRUE(cluster.StartCoordinator().ok());
  auto client = cluster.Client();
  ASSERT_NE(client, nullptr);
  const v1::JobSpec good_spec = FakeSpec("good", 2 * kFakeFrames, 1);
  const std::string bad = Submit(*client, FakeSpec("bad", 2 * kFakeFrames, 2));
  const std::string good = Submit(*client, good_spec);
  ASSERT_EQ(WaitState(*client, bad, v1::JOB_RUNNING), v1::JOB_RUNNING);
  ASSERT_EQ(WaitState(*client, good, v1::JOB_RUNNING), v1::JOB_RUNNING);
  cluster.coordinator().Stop();
  ASSERT_TRUE(cluster.coordinator().Wait().ok());
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(cluster.options().store_path.c_str(), &db), SQLITE_OK);
    const std::string sql = "UPDATE windows SET idx = 99 WHERE job_id = '" + bad + "' AND idx = 0";
    ASSERT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(db);
  }
  ASSERT_TRUE(cluster.StartCoordinator().ok()) << "one bad row stopped the coordinator";
  client = cluster.Client();
  auto info = cluster.WaitTerminal(*client, bad);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_EQ(info->state(), v1::JOB_FAILED);
  EXPECT_EQ(info->error().code(), v1::DATA_LOSS);
  EXPECT_NE(info->error().message().find("job " + bad + " window index 99 out of range"),
            std::string::npos)
      << info->error().message();
  cluster.AddWorker();
  ASSERT_TRUE(cluster.StartWorkers().ok());
  info = cluster.WaitTerminal(*client, good);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
  EXPECT_EQ(*ReadFileBytes(info->output_path()), *FakeReference(good_spec, kFakeHash));
}

// Defect 12: 64 KiB of junk from one peer made 338 log lines; rejections are rate-limited per
// peer (5 a minute), and peers are named in hex.
TEST(FaultInProcessTest, JunkFromOnePeerIsLoggedAFewTimesOnly) {
  LogCapture logs;
  InProcessCluster cluster;
  ASSERT_TRUE(cluster.StartCoordinator().ok());
  zmq::socket_t junk(cluster.context(), zmq::socket_type::dealer);
  junk.set(zmq::sockopt::linger, 0);
  junk.set(zmq::sockopt::sndhwm, 0);
  junk.connect(cluster.coordinator().client_endpoint());
  std::string garbage(200, '\x01');
  for (int i = 0; i < 300; ++i) junk.send(zmq::buffer(garbage), zmq::send_flags::none);
  // Each junk message is answered with an error; read them all back, so all were handled.
  int answered = 0;
  zmq::pollitem_t item{junk.handle(), 0, ZMQ_POLLIN, 0};
  while (answered < 300 && zmq::poll(&item, 1, std::chrono::milliseconds(10000)) > 0) {
    std::vector<zmq::message_t> parts;
    (void)zmq::recv_multipart(junk, std::back_inserter(parts));
    ++answered;
  }
  EXPECT_EQ(answered, 300);
  cluster.coordinator().Stop();
  (void)cluster.coordinator().Wait();
  const std::string text = logs.text();
  size_t lines = 0;
  for (size_t p = text.find("rejected message from client peer"); p != std::string::npos;
       p = text.find("rejected message from client peer", p + 1)) {
    ++lines;
  }
  EXPECT_EQ(lines, 5u) << text.substr(0, 2000);
  EXPECT_EQ(text.find('\x01'), std::string::npos) << "raw peer bytes in the log";
}

// Defect 8: a job whose outputs could not be written (disk full) was FAILED for good although
// every window result was in the store, and partial files stayed. Now the partial files are
// removed and `lodge retry` writes the outputs from the stored results, recomputing nothing.
TEST_F(FaultTest, JobWhoseOutputsFailedIsRetriedWithoutRecomputing) {
  Endpoints ep;
  auto c = StartCoordinator(&ep, "1", {}, {"LODGE_FAKE_FAIL_WRITE_OUTPUTS=1"});
  auto w = StartWorker(ep, "w");
  const std::string job = SubmitSong(ep);
  auto info = WaitTerminal(ep, job);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  ASSERT_EQ(info->state(), v1::JOB_FAILED);
  EXPECT_EQ(info->error().code(), v1::RESOURCE_EXHAUSTED);
  EXPECT_NE(info->error().message().find("No space left on device"), std::string::npos)
      << info->error().message();
  const std::string job_dir = dir_ + "/out/" + job;
  EXPECT_FALSE(std::filesystem::exists(job_dir + "/dance_song.npy")) << "a partial output was left";
  auto [rc, out] = Lodge({"retry", job, "--coordinator", ep.clients});
  EXPECT_EQ(rc, 0) << out;
  EXPECT_EQ(out, job + " RUNNING\n");
  info = WaitTerminal(ep, job);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
  ExpectOutputMatchesSingleProcessRun(*info);
  for (const auto& at : Attempts(job)) {
    EXPECT_EQ(at.attempt, 1) << "window " << at.idx << " was recomputed";
  }
  auto [rc2, err] = LodgeStderr({"retry", job, "--coordinator", ep.clients});
  EXPECT_EQ(rc2, 1);
  EXPECT_NE(err.find("lodge retry: job " + job + " is SUCCEEDED; only a FAILED job can be retried"),
            std::string::npos)
      << err;
}

// Defect 4: the coordinator accepted a result for any window and attempt from any registered
// worker (a rogue's zeros were recorded as the honest worker's attempt and the job SUCCEEDED
// with a wrong output), and every result freed a slot (a capacity-1 rogue was sent more).
TEST(FaultInProcessTest, ForgedResultIsRefusedItsSenderDisconnectedAndTheOutputExact) {
  InProcessCluster cluster;
  ASSERT_TRUE(cluster.StartCoordinator().ok());
  std::promise<void> honest_started, release;
  std::shared_future<void> released = release.get_future().share();
  FakeExecutor* honest = cluster.AddWorker();
  honest->on_start = [&, released](const v1::SegmentTask& t) {
    if (t.window_index() == 0 && t.attempt() == 1) {
      honest_started.set_value();
      released.wait_for(std::chrono::seconds(30));  // bounded: a failing test still ends
    }
  };
  ASSERT_TRUE(cluster.StartWorkers().ok());
  auto client = cluster.Client();
  ASSERT_NE(client, nullptr);
  const v1::JobSpec spec = FakeSpec("song", 3 * kFakeFrames, 11);
  v1::ClientRequest req;
  *req.mutable_submit()->mutable_spec() = spec;
  auto reply = client->Call(req);
  ASSERT_TRUE(reply.ok()) << reply.status().ToString();
  const std::string job = reply->submit().job_id();
  honest_started.get_future().wait();  // window 0 attempt 1 is on the honest worker

  RogueWorker rogue(cluster.context(), cluster.coordinator().worker_endpoint());
  std::optional<v1::CoordinatorToWorker> m;
  do {
    m = rogue.Next(10000);
    ASSERT_TRUE(m.has_value()) << "the rogue got no segment";
  } while (!m->has_segment());
  int segments = 1;
  // Zeros for window 0, which runs on the honest worker.
  v1::WorkerToCoordinator forged;
  auto* r = forged.mutable_result();
  r->set_job_id(job);
  r->set_window_index(0);
  r->set_attempt(1);
  std::vector<float> zeros(static_cast<size_t>(kFakeFrames) * kFakeNfeats, 0.0f);
  transport::TensorToProto(zeros.data(), {kFakeFrames, kFakeNfeats}, r->mutable_motion());
  rogue.Send(forged);
  std::string errors;
  EXPECT_TRUE(rogue.UntilDisconnect(10000, &segments, &errors)) << "the liar was not disconnected";
  EXPECT_EQ(segments, 1) << "a forged result freed a slot of the capacity-1 rogue";
  EXPECT_NE(
      errors.find("sent a result for job " + job + " window 0 attempt 1, which was not sent to it"),
      std::string::npos)
      << errors;
  release.set_value();
  auto info = cluster.WaitTerminal(*client, job);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
  auto out = ReadFileBytes(info->output_path());
  auto ref = FakeReference(spec, kFakeHash);
  ASSERT_TRUE(out.ok() && ref.ok());
  EXPECT_EQ(*out, *ref) << "a forged window reached the output";
}

// Defect 7: stitching waited behind every queued global stage (head-of-line blocking), and a
// cancelled QUEUED job still had its global stage computed.
TEST(FaultInProcessTest, FinishingNeverWaitsBehindAGlobalStageAndCancelledStagesAreSkipped) {
  InProcessCluster cluster;
  std::promise<void> slow_started, release;
  std::shared_future<void> released = release.get_future().share();
  std::atomic<int> cancelled_plans{0};
  cluster.backend().on_plan = [&, released](const v1::JobSpec& spec) {
    if (spec.song() == "slow") {
      slow_started.set_value();
      released.wait_for(std::chrono::seconds(30));  // bounded: a failing test still ends
    }
    if (spec.song() == "cancelled") ++cancelled_plans;
  };
  ASSERT_TRUE(cluster.StartCoordinator().ok());  // one background thread per pool (default)
  auto client = cluster.Client();
  ASSERT_NE(client, nullptr);
  const v1::JobSpec ready_spec = FakeSpec("ready", 2 * kFakeFrames, 1);
  const std::string ready = Submit(*client, ready_spec);
  ASSERT_EQ(WaitState(*client, ready, v1::JOB_RUNNING), v1::JOB_RUNNING);  // no worker yet
  const std::string slow = Submit(*client, FakeSpec("slow", kFakeFrames, 2));
  slow_started.get_future().wait();  // the global stage of "slow" holds the planner
  const std::string cancelled = Submit(*client, FakeSpec("cancelled", kFakeFrames, 3));
  v1::ClientRequest cancel;
  cancel.mutable_cancel()->set_job_id(cancelled);
  ASSERT_TRUE(client->Call(cancel).ok());
  const std::string last = Submit(*client, FakeSpec("last", kFakeFrames, 4));
  cluster.AddWorker();
  ASSERT_TRUE(cluster.StartWorkers().ok());
  // "ready" finishes while "slow" is still in its global stage.
  auto info = cluster.WaitTerminal(*client, ready, 10000);
  ASSERT_TRUE(info.ok()) << "stitching waited behind a global stage: " << info.status().ToString();
  EXPECT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
  EXPECT_EQ(*ReadFileBytes(info->output_path()), *FakeReference(ready_spec, kFakeHash));
  release.set_value();
  for (const std::string& job : {slow, last}) {
    info = cluster.WaitTerminal(*client, job);
    ASSERT_TRUE(info.ok()) << info.status().ToString();
    EXPECT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
  }
  // One planner thread, FIFO: "cancelled" came before "last", so its stage was skipped.
  EXPECT_EQ(cancelled_plans.load(), 0) << "a cancelled job's global stage was computed";
}

// A client socket that sends without waiting for replies (a client parking watches).
class RawClient {
 public:
  RawClient(zmq::context_t& ctx, const std::string& endpoint)
      : socket_(ctx, zmq::socket_type::dealer) {
    socket_.set(zmq::sockopt::linger, 0);
    socket_.set(zmq::sockopt::sndhwm, 0);  // no limit: the hog's 4100 requests all go out
    socket_.connect(endpoint);
  }
  void Send(const v1::ClientRequest& req) {
    ASSERT_TRUE(
        transport::SendEnvelope(socket_, nullptr, req, transport::kDefaultMaxMessageBytes).ok());
  }
  std::optional<v1::ClientReply> Next(int timeout_ms) {
    zmq::pollitem_t item{socket_.handle(), 0, ZMQ_POLLIN, 0};
    if (zmq::poll(&item, 1, std::chrono::milliseconds(timeout_ms)) <= 0) return std::nullopt;
    auto env = transport::ReceiveEnvelope(socket_, false, transport::kDefaultMaxMessageBytes);
    v1::ClientReply reply;
    if (!env.ok() || !reply.ParseFromString(env->body)) return std::nullopt;
    return reply;
  }

 private:
  zmq::socket_t socket_;
};

v1::ClientRequest WatchRequest(const std::string& job, uint64_t request_id, uint32_t wait_ms) {
  v1::ClientRequest req;
  req.set_request_id(request_id);
  req.mutable_status()->set_job_id(job);
  req.mutable_status()->set_wait_ms(wait_ms);
  req.mutable_status()->set_known_state(v1::JOB_RUNNING);
  req.mutable_status()->set_known_windows_done(0);
  return req;
}

// Defect 10: one client parked 4096 watches with a huge wait_ms, after which every other
// client's `status --wait` was answered at once (busy polling). Now a client parks at most
// kMaxWatchesPerClient (16): another client's watch still parks and is answered on the change.
TEST(FaultInProcessTest, OneClientCannotExhaustTheStatusWatches) {
  InProcessCluster cluster;
  ASSERT_TRUE(cluster.StartCoordinator().ok());
  auto client = cluster.Client();
  ASSERT_NE(client, nullptr);
  const std::string job = Submit(*client, FakeSpec("song", 2 * kFakeFrames, 1));
  ASSERT_EQ(WaitState(*client, job, v1::JOB_RUNNING), v1::JOB_RUNNING);  // no worker: stays
  RawClient hog(cluster.context(), cluster.coordinator().client_endpoint());
  for (uint64_t i = 1; i <= 4100; ++i) hog.Send(WatchRequest(job, i, 0xffffffffu));
  // The hog's own oldest watches were answered to make room for its newer ones.
  auto answered = hog.Next(10000);
  ASSERT_TRUE(answered.has_value());
  EXPECT_EQ(answered->request_id(), 1u);
  // Another client: a watch, then (same connection, so after it) a cancel of the job.
  RawClient other(cluster.context(), cluster.coordinator().client_endpoint());
  other.Send(WatchRequest(job, 7, 60000));
  v1::ClientRequest cancel;
  cancel.set_request_id(8);
  cancel.mutable_cancel()->set_job_id(job);
  other.Send(cancel);
  std::optional<v1::ClientReply> watch_reply;
  for (int i = 0; i < 2; ++i) {
    auto r = other.Next(10000);
    ASSERT_TRUE(r.has_value());
    if (r->request_id() == 7) watch_reply = r;
  }
  ASSERT_TRUE(watch_reply.has_value());
  EXPECT_EQ(watch_reply->status().job().state(), v1::JOB_CANCELLED)
      << "the watch was not parked: answered before the change";
}

}  // namespace
}  // namespace lodge::testing
