#include "tests/cluster/process_cluster.h"

#include <chrono>
#include <csignal>

#include "common/base/file_util.h"
#include "common/pipeline/generate.h"
#include "common/pipeline_wire/segment_convert.h"
#include "common/transport/client.h"
#include "tests/cluster/fake_pipeline.h"
#include "tests/util/test_util.h"

namespace lodge::testing {
namespace {

// The endpoints of a coordinator's "LISTENING workers=<w> clients=<c>" line.
void ReadListening(Subprocess& coordinator, Endpoints* ep, const std::string& dir, int timeout_ms) {
  auto line = coordinator.ReadLineStartingWith("LISTENING ", timeout_ms);
  EXPECT_TRUE(line.has_value()) << "coordinator did not start; see " << dir;
  if (!line) return;
  const auto w = line->find("workers="), c = line->find(" clients=");
  ep->workers = line->substr(w + 8, c - w - 8);
  ep->clients = line->substr(c + 9);
}

}  // namespace

void ProcessClusterTest::SetUp() {
  dir_ = ScratchDir();
  store_ = dir_ + "/jobs.db";
  song_ = dir_ + "/dance_song.npy";
  const auto npy = FakeFeaturesNpy(kSongFrames, 77);
  ASSERT_TRUE(WriteFileAtomically(song_, npy.data(), npy.size()).ok());
}

std::unique_ptr<Subprocess> ProcessClusterTest::StartCoordinator(Endpoints* ep,
                                                                 const std::string& tag,
                                                                 std::vector<std::string> extra,
                                                                 std::vector<std::string> env,
                                                                 bool expect_listening) {
  const std::string wb = ep->workers.empty() ? "tcp://127.0.0.1:*" : ep->workers;
  const std::string cb = ep->clients.empty() ? "tcp://127.0.0.1:*" : ep->clients;
  std::vector<std::string> argv = {LODGE_FAKE_COORDINATOR_BIN,
                                   "--model",
                                   "model-a",
                                   "--workers-bind",
                                   wb,
                                   "--clients-bind",
                                   cb,
                                   "--store",
                                   store_,
                                   "--output-dir",
                                   dir_ + "/out",
                                   "--heartbeat",
                                   std::to_string(kHeartbeatMs) + "ms",
                                   "--liveness",
                                   "3"};
  argv.insert(argv.end(), extra.begin(), extra.end());
  auto p = std::make_unique<Subprocess>(argv, dir_ + "/coordinator-" + tag + ".log", env);
  if (!expect_listening) return p;
  ReadListening(*p, ep, dir_, kStartMs);
  return p;
}

std::unique_ptr<Subprocess> ProcessClusterTest::StartWorker(
    const Endpoints& ep, const std::string& name, int block_window, const std::string& model,
    std::vector<std::string> env, std::vector<std::string> extra) {
  if (block_window >= 0) env.push_back("LODGE_FAKE_BLOCK_WINDOW=" + std::to_string(block_window));
  std::vector<std::string> argv = {LODGE_FAKE_WORKER_BIN,
                                   "--connect",
                                   ep.workers,
                                   "--model",
                                   model,
                                   "--name",
                                   name,
                                   "--heartbeat",
                                   std::to_string(kHeartbeatMs) + "ms",
                                   "--reconnect",
                                   "100ms",
                                   "--reconnect-max",
                                   "400ms"};
  argv.insert(argv.end(), extra.begin(), extra.end());
  return std::make_unique<Subprocess>(argv, dir_ + "/worker-" + name + ".log", env);
}

std::pair<int, std::string> ProcessClusterTest::Lodge(std::vector<std::string> args,
                                                      std::vector<std::string> env) {
  args.insert(args.begin(), LODGE_CLI_BIN);
  return RunCommand(std::move(args), std::move(env));
}

std::pair<int, std::string> ProcessClusterTest::LodgeStderr(std::vector<std::string> args,
                                                            std::vector<std::string> env) {
  args.insert(args.begin(), LODGE_CLI_BIN);
  const std::string err = dir_ + "/lodge-" + std::to_string(++lodge_runs_) + ".stderr";
  Subprocess p(std::move(args), err, std::move(env));
  const int rc = p.Wait(20000);
  return {rc, FileText(err)};
}

std::string ProcessClusterTest::SubmitSong(const Endpoints& ep) {
  auto [rc, out] =
      Lodge({"submit", song_, "--coordinator", ep.clients, "--seed", "42", "--genre", "5"});
  EXPECT_EQ(rc, 0) << out;
  while (!out.empty() && out.back() == '\n') out.pop_back();
  return out;
}

v1::JobSpec ProcessClusterTest::SubmittedSpec() {
  v1::JobSpec spec;
  spec.set_song("dance_song");
  auto bytes = ReadFileString(song_);
  spec.set_features_npy(*bytes);
  spec.set_genre(5);
  spec.set_seed(42);
  spec.set_noise(v1::NOISE_PHILOX);
  spec.set_compat("improved");
  transport::SamplerOptionsToProto(pipeline::DefaultLocalSamplerOptions(), spec.mutable_sampler());
  spec.set_global_steps(
      pipeline::GlobalSamplerOptions().steps);  // always sent (job_spec_convert.h)
  return spec;
}

StatusOr<v1::ClientReply> ProcessClusterTest::Call(const Endpoints& ep,
                                                   const v1::ClientRequest& request,
                                                   int timeout_ms) {
  zmq::context_t ctx;
  transport::ClientOptions opt;
  opt.endpoint = ep.clients;
  opt.timeout_ms = timeout_ms;
  LODGE_ASSIGN_OR_RETURN(auto client, transport::CoordinatorClient::Connect(ctx, opt));
  return client->Call(request);
}

StatusOr<v1::JobInfo> ProcessClusterTest::WaitTerminal(const Endpoints& ep, const std::string& job,
                                                       int timeout_ms) {
  zmq::context_t ctx;
  transport::ClientOptions opt;
  opt.endpoint = ep.clients;
  opt.timeout_ms = 3000;
  LODGE_ASSIGN_OR_RETURN(auto client, transport::CoordinatorClient::Connect(ctx, opt));
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  v1::JobInfo info;
  info.set_windows_done(-1);
  while (std::chrono::steady_clock::now() < deadline) {
    v1::ClientRequest req;
    req.mutable_status()->set_job_id(job);
    req.mutable_status()->set_wait_ms(1000);
    req.mutable_status()->set_known_state(info.state());
    req.mutable_status()->set_known_windows_done(info.windows_done());
    auto reply = client->Call(req);
    if (!reply.ok()) continue;  // e.g. a coordinator restarting
    info = reply->status().job();
    if (info.state() == v1::JOB_SUCCEEDED || info.state() == v1::JOB_FAILED ||
        info.state() == v1::JOB_CANCELLED) {
      return info;
    }
  }
  return DeadlineExceededError("job " + job + " did not finish");
}

void ProcessClusterTest::ExpectOutputMatchesSingleProcessRun(const v1::JobInfo& info) {
  auto ref = FakeReference(SubmittedSpec(), "fake:model-a");
  ASSERT_TRUE(ref.ok()) << ref.status().ToString();
  auto out = ReadFileBytes(info.output_path());
  ASSERT_TRUE(out.ok()) << out.status().ToString();
  EXPECT_EQ(*out, *ref) << "cluster output differs from the single-process run";
}

std::vector<coordinator::AttemptRow> ProcessClusterTest::Attempts(const std::string& job) {
  auto store = coordinator::JobStore::Open(store_);
  EXPECT_TRUE(store.ok()) << store.status().ToString();
  if (!store.ok()) return {};
  auto a = (*store)->LoadAttempts(job);
  EXPECT_TRUE(a.ok());
  return a.ok() ? *a : std::vector<coordinator::AttemptRow>{};
}

std::string ProcessClusterTest::FileText(const std::string& path) {
  auto s = ReadFileString(path);
  return s.ok() ? *s : std::string();
}

void ProcessClusterTest::MakeRealSong(RealSong* song) {
  song->bundle = dir_ + "/tiny.safetensors";
  auto [rc, out] = Lodge({"convert", "--random", "--preset", "tiny", "-o", song->bundle});
  ASSERT_EQ(rc, 0) << out;
  song->features = dir_ + "/song1300.npy";
  const auto npy = FakeFeaturesNpy(1300, 3);
  ASSERT_TRUE(WriteFileAtomically(song->features, npy.data(), npy.size()).ok());
  std::tie(rc, out) = Lodge({"generate", "--features", song->features, "-m", song->bundle,
                             "--steps", "2", "--seed", "9", "-o", dir_ + "/generated"});
  ASSERT_EQ(rc, 0) << out;
  auto generated = ReadFileBytes(dir_ + "/generated/song1300.npy");
  ASSERT_TRUE(generated.ok()) << generated.status().ToString();
  song->generated = *std::move(generated);
}

std::unique_ptr<Subprocess> ProcessClusterTest::StartRealCoordinator(
    Endpoints* ep, const RealSong& song, const std::string& db, const std::string& out,
    const std::string& log, std::vector<std::string> extra) {
  std::vector<std::string> argv = {LODGE_COORDINATOR_BIN,
                                   "--model",
                                   song.bundle,
                                   "--workers-bind",
                                   "tcp://127.0.0.1:*",
                                   "--clients-bind",
                                   "tcp://127.0.0.1:*",
                                   "--store",
                                   db,
                                   "--output-dir",
                                   out,
                                   "--heartbeat",
                                   std::to_string(kHeartbeatMs) + "ms"};
  argv.insert(argv.end(), extra.begin(), extra.end());
  auto p = std::make_unique<Subprocess>(argv, log);
  // A real coordinator loads and hashes its bundle first.
  ReadListening(*p, ep, dir_, 30000);
  return p;
}

std::unique_ptr<Subprocess> ProcessClusterTest::StartRealWorker(const Endpoints& ep,
                                                                const RealSong& song,
                                                                const std::string& name,
                                                                const std::string& log,
                                                                std::vector<std::string> extra) {
  std::vector<std::string> argv = {LODGE_WORKER_BIN,
                                   "--connect",
                                   ep.workers,
                                   "--model",
                                   song.bundle,
                                   "--heartbeat",
                                   std::to_string(kHeartbeatMs) + "ms",
                                   "--name",
                                   name};
  argv.insert(argv.end(), extra.begin(), extra.end());
  return std::make_unique<Subprocess>(argv, log);
}

std::string ProcessClusterTest::SubmitWaitGet(const Endpoints& ep, const RealSong& song,
                                              const std::string& got_dir) {
  auto [rc, out] =
      Lodge({"submit", song.features, "--coordinator", ep.clients, "--steps", "2", "--seed", "9"});
  EXPECT_EQ(rc, 0) << out;
  if (rc != 0) return "";
  const std::string job = out.substr(0, out.find('\n'));
  std::tie(rc, out) = Lodge({"wait", job, "--coordinator", ep.clients});
  EXPECT_EQ(rc, 0) << out;
  std::tie(rc, out) = Lodge({"get", job, "-o", got_dir, "--coordinator", ep.clients});
  EXPECT_EQ(rc, 0) << out;
  return job;
}

void ProcessClusterTest::ExpectGotMatchesGenerate(const RealSong& song,
                                                  const std::string& got_dir) {
  auto got = ReadFileBytes(got_dir + "/song1300.npy");
  ASSERT_TRUE(got.ok()) << got.status().ToString();
  EXPECT_EQ(*got, song.generated) << "cluster output differs from lodge generate";
}

void ProcessClusterTest::StopCleanly(Subprocess& coordinator,
                                     std::vector<std::unique_ptr<Subprocess>>& workers) {
  coordinator.Signal(SIGTERM);
  EXPECT_EQ(coordinator.Wait(10000), 0);
  for (auto& w : workers) {
    w->Signal(SIGTERM);
    EXPECT_EQ(w->Wait(10000), 0);
  }
}

}  // namespace lodge::testing
