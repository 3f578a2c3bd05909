// System faults (label faults; issue 11 "Make it stay fixed"): a real network cut between a
// worker and the coordinator (the worker in its own network namespace behind a veth pair whose
// link is taken down and up again) and a real full disk (a small tmpfs) for the outputs and,
// separately, for the job store. Each job ends byte-identical to the fault-free run, or FAILED
// with a reason naming the path, leaves no partial files, and `lodge retry` ends it
// byte-identical once space is back. These need root (ip netns, mount); where that is not
// permitted each case is SKIPPED with the reason (ctest shows it as skipped). No sleeps.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <filesystem>

#include "common/base/file_util.h"
#include "tests/cluster/process_cluster.h"
#include "tests/cluster/subprocess.h"

namespace lodge::testing {
namespace {

constexpr int kExitMs = 10000;

// Runs a system command; "" when it exited 0, else its exit status and output.
std::string System(std::vector<std::string> argv) {
  std::string cmd;
  for (const auto& a : argv) cmd += a + " ";
  argv.insert(argv.begin(), {"/bin/sh", "-c", "exec \"$0\" \"$@\" 2>&1"});
  auto [rc, out] = RunCommand(std::move(argv));
  return rc == 0 ? std::string() : cmd + "-> exit " + std::to_string(rc) + ": " + out;
}

// A network namespace joined to this one by a veth pair (/30 of 10.250.0.0/16 picked from the
// pid, so parallel test processes do not collide). Down()/Up() cut and restore the link.
class VethNamespace {
 public:
  static std::unique_ptr<VethNamespace> Create(std::string* why_not) {
    auto v = std::unique_ptr<VethNamespace>(new VethNamespace());
    const int slot = static_cast<int>(::getpid() % 16384);
    const std::string net = "10.250." + std::to_string(slot / 64) + ".";
    v->host_ip_ = net + std::to_string(slot % 64 * 4 + 1);
    const std::string ns_ip = net + std::to_string(slot % 64 * 4 + 2);
    for (const std::vector<std::string>& step : std::vector<std::vector<std::string>>{
             {"ip", "netns", "add", v->ns_},
             {"ip", "link", "add", v->host_if_, "type", "veth", "peer", "name", v->ns_if_},
             {"ip", "link", "set", v->ns_if_, "netns", v->ns_},
             {"ip", "addr", "add", v->host_ip_ + "/30", "dev", v->host_if_},
             {"ip", "link", "set", v->host_if_, "up"},
             {"ip", "-n", v->ns_, "addr", "add", ns_ip + "/30", "dev", v->ns_if_},
             {"ip", "-n", v->ns_, "link", "set", v->ns_if_, "up"},
             {"ip", "-n", v->ns_, "link", "set", "lo", "up"}}) {
      *why_not = System(step);
      if (!why_not->empty()) return nullptr;  // the destructor removes what was made
    }
    return v;
  }
  ~VethNamespace() {
    (void)System({"ip", "link", "del", host_if_});
    (void)System({"ip", "netns", "del", ns_});
  }
  const std::string& host_ip() const { return host_ip_; }
  // argv prefix that runs a program inside the namespace (nsenter execs it: same pid).
  std::vector<std::string> Enter() const {
    return {"/usr/bin/nsenter", "--net=/run/netns/" + ns_, "--"};
  }
  std::string Down() { return System({"ip", "link", "set", host_if_, "down"}); }
  std::string Up() { return System({"ip", "link", "set", host_if_, "up"}); }

 private:
  VethNamespace()
      : ns_("lodge-test-" + std::to_string(::getpid())),
        host_if_("lc" + std::to_string(::getpid())),
        ns_if_("lw" + std::to_string(::getpid())) {}
  std::string ns_, host_if_, ns_if_, host_ip_;
};

// A tmpfs of `size` mounted on `dir` (created) while it lives.
class Tmpfs {
 public:
  static std::unique_ptr<Tmpfs> Mount(const std::string& dir, const std::string& size,
                                      std::string* why_not) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    *why_not = System({"mount", "-t", "tmpfs", "-o", "size=" + size, "tmpfs", dir});
    if (!why_not->empty()) return nullptr;
    return std::unique_ptr<Tmpfs>(new Tmpfs(dir));
  }
  ~Tmpfs() { (void)System({"umount", "-l", dir_}); }
  // Writes `path` until the file system is full (ENOSPC); the bytes written.
  static size_t Fill(const std::string& path) {
    UniqueFd fd(::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644));
    const std::string chunk(4096, 'x');
    size_t total = 0;
    while (fd.get() >= 0 && ::write(fd.get(), chunk.data(), chunk.size()) > 0)
      total += chunk.size();
    return total;
  }

 private:
  explicit Tmpfs(std::string dir) : dir_(std::move(dir)) {}
  std::string dir_;
};

// Regular files under `dir` (recursive), for "no partial files".
std::vector<std::string> FilesUnder(const std::string& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (auto it = std::filesystem::recursive_directory_iterator(dir, ec);
       !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec)) {
    if (it->is_regular_file()) out.push_back(it->path().string());
  }
  return out;
}

class SystemFaultTest : public ProcessClusterTest {};

// A network cut (the veth link down) while the worker computes window 3: the coordinator hears
// nothing and evicts it, the worker gives up on the silent coordinator (its segment is
// cancelled); once the link is back the worker reconnects, window 3 runs again, and the job
// ends byte-identical.
TEST_F(SystemFaultTest, NetworkCutBetweenWorkerAndCoordinatorEndsByteIdentical) {
  std::string why;
  auto net = VethNamespace::Create(&why);
  if (!net) GTEST_SKIP() << "network namespaces not permitted here: " << why;
  Endpoints ep;
  ep.workers = "tcp://" + net->host_ip() + ":*";
  auto c = StartCoordinator(&ep, "1");
  std::vector<std::string> argv = net->Enter();
  for (const std::string& a :
       {std::string(LODGE_FAKE_WORKER_BIN), std::string("--connect"), ep.workers,
        std::string("--model"), std::string("model-a"), std::string("--name"), std::string("w"),
        std::string("--heartbeat"), std::to_string(kHeartbeatMs) + "ms", std::string("--reconnect"),
        std::string("100ms"), std::string("--reconnect-max"), std::string("400ms")}) {
    argv.push_back(a);
  }
  Subprocess w(argv, dir_ + "/worker-w.log",
               {"LODGE_FAKE_BLOCK_WINDOW=3", "LODGE_FAKE_BLOCK_FIRST_ONLY=1"});
  const std::string job = SubmitSong(ep);
  ASSERT_TRUE(w.ReadLineStartingWith("STARTED " + job + " 3 1", kStartMs)) << w.output();
  ASSERT_EQ(net->Down(), "");
  // Only a cut makes the worker give up (the coordinator keeps running and sending).
  ASSERT_TRUE(w.ReadLineStartingWith("CANCELLED " + job + " 3 1", kStartMs)) << w.output();
  ASSERT_EQ(net->Up(), "");
  auto info = WaitTerminal(ep, job);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
  ExpectOutputMatchesSingleProcessRun(*info);
  std::vector<std::string> outcomes;
  for (const auto& at : Attempts(job)) {
    if (at.idx == 3) outcomes.push_back(at.outcome);
  }
  EXPECT_EQ(outcomes, (std::vector<std::string>{"lost", "ok"}));
  c->Signal(SIGTERM);
  EXPECT_EQ(c->Wait(kExitMs), 0);
  w.Signal(SIGTERM);
  EXPECT_EQ(w.Wait(kExitMs), 0);
}

// A full disk for the outputs (a 1 MiB tmpfs, nearly filled): the job ends FAILED with
// RESOURCE_EXHAUSTED naming its output path, no partial file is left, and once space is freed
// `lodge retry` writes the outputs from the stored results, byte-identical.
TEST_F(SystemFaultTest, FullDiskForOutputsFailsCleanlyAndRetryEndsByteIdentical) {
  std::string why;
  const std::string out = dir_ + "/out";
  auto fs = Tmpfs::Mount(out, "1m", &why);
  if (!fs) GTEST_SKIP() << "mount -t tmpfs not permitted here: " << why;
  const std::string filler = dir_ + "/out/filler";
  ASSERT_GT(Tmpfs::Fill(filler), 0u);
  ASSERT_EQ(::truncate(filler.c_str(), 896 * 1024), 0);  // 128 KiB left: less than the output
  {
    Endpoints ep;
    auto c = StartCoordinator(&ep, "1");
    auto w = StartWorker(ep, "w");
    const std::string job = SubmitSong(ep);
    auto info = WaitTerminal(ep, job);
    ASSERT_TRUE(info.ok()) << info.status().ToString();
    ASSERT_EQ(info->state(), v1::JOB_FAILED);
    EXPECT_EQ(info->error().code(), v1::RESOURCE_EXHAUSTED) << info->error().message();
    EXPECT_NE(info->error().message().find(out + "/" + job), std::string::npos)
        << info->error().message();
    EXPECT_NE(info->error().message().find("No space left on device"), std::string::npos)
        << info->error().message();
    EXPECT_EQ(FilesUnder(out), std::vector<std::string>{filler}) << "partial files were left";
    ASSERT_EQ(::unlink(filler.c_str()), 0);  // space is back
    auto [rc, text] = Lodge({"retry", job, "--coordinator", ep.clients});
    EXPECT_EQ(rc, 0) << text;
    EXPECT_EQ(text, job + " RUNNING\n");
    info = WaitTerminal(ep, job);
    ASSERT_TRUE(info.ok()) << info.status().ToString();
    ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
    ExpectOutputMatchesSingleProcessRun(*info);
    for (const auto& at : Attempts(job))
      EXPECT_EQ(at.attempt, 1) << "window " << at.idx << " recomputed";
    c->Signal(SIGTERM);
    EXPECT_EQ(c->Wait(kExitMs), 0);
  }
}

// A full disk for the job store (a 4 MiB tmpfs, filled once the job is planned): no window
// result can be stored, so the job ends FAILED with the store's path and "database or disk is
// full" (the coordinator keeps serving); once space is freed `lodge retry` ends it
// byte-identical.
TEST_F(SystemFaultTest, FullDiskForTheStoreFailsCleanlyAndRetryEndsByteIdentical) {
  std::string why;
  auto fs = Tmpfs::Mount(dir_ + "/store", "4m", &why);
  if (!fs) GTEST_SKIP() << "mount -t tmpfs not permitted here: " << why;
  store_ = dir_ + "/store/jobs.db";
  const std::string filler = dir_ + "/store/filler";
  {
    Endpoints ep;
    auto c = StartCoordinator(&ep, "1");
    const std::string job = SubmitSong(ep);  // planned with no worker: RUNNING, windows stored
    v1::ClientRequest status;
    status.mutable_status()->set_job_id(job);
    status.mutable_status()->set_wait_ms(5000);
    status.mutable_status()->set_known_state(v1::JOB_QUEUED);
    auto running = Call(ep, status, 10000);
    ASSERT_TRUE(running.ok()) << running.status().ToString();
    ASSERT_EQ(running->status().job().state(), v1::JOB_RUNNING);
    ASSERT_GT(Tmpfs::Fill(filler), 0u);
    auto w = StartWorker(ep, "w");
    auto info = WaitTerminal(ep, job);
    ASSERT_TRUE(info.ok()) << info.status().ToString();
    ASSERT_EQ(info->state(), v1::JOB_FAILED);
    EXPECT_NE(info->error().message().find(store_), std::string::npos) << info->error().message();
    EXPECT_NE(info->error().message().find("database or disk is full"), std::string::npos)
        << info->error().message();
    ASSERT_EQ(::unlink(filler.c_str()), 0);  // space is back
    auto [rc, text] = Lodge({"retry", job, "--coordinator", ep.clients});
    EXPECT_EQ(rc, 0) << text;
    info = WaitTerminal(ep, job);
    ASSERT_TRUE(info.ok()) << info.status().ToString();
    ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
    ExpectOutputMatchesSingleProcessRun(*info);
    c->Signal(SIGTERM);
    EXPECT_EQ(c->Wait(kExitMs), 0);
    w->Signal(SIGTERM);
    EXPECT_EQ(w->Wait(kExitMs), 0);
  }
}

}  // namespace
}  // namespace lodge::testing
