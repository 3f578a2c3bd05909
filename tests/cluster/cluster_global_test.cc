// `lodge-coordinator --global-stage workers` as separate processes on loopback (label
// integration; proto/README.md §5.7). The product executables with a random tiny bundle give
// the bytes of `--global-stage coordinator` and of `lodge generate`; with the fake pipeline
// (tests/cluster/fake_*_main.cc) a worker killed during a global task, a coordinator killed
// mid-global-stage and an old-style worker (no capability). Waits are on stdout lines and the
// coordinator's status watch; no sleeps.
#include <gtest/gtest.h>
#include <signal.h>

#include <map>

#include "common/base/file_util.h"
#include "coordinator/job_store.h"
#include "tests/cluster/fake_pipeline.h"
#include "tests/cluster/process_cluster.h"
#include "tests/cluster/subprocess.h"
#include "tests/util/test_util.h"

namespace lodge::testing {
namespace {

const std::vector<std::string> kOnWorkers = {"--global-stage", "workers"};

class ClusterGlobalTest : public ProcessClusterTest {
 protected:
  void ExpectGlobalReferenceOutput(const v1::JobInfo& info) {
    auto ref = FakeGlobalReference(SubmittedSpec(), "fake:model-a");
    ASSERT_TRUE(ref.ok()) << ref.status().ToString();
    auto out = ReadFileBytes(info.output_path());
    ASSERT_TRUE(out.ok()) << out.status().ToString();
    EXPECT_EQ(*out, *ref) << "cluster output differs from the single-process run";
  }
  // Outcomes per attempts-table idx (global window g at -1 - g).
  std::map<int, std::vector<std::string>> Outcomes(const std::string& job) {
    std::map<int, std::vector<std::string>> out;
    for (const auto& at : Attempts(job)) out[at.idx].push_back(at.outcome);
    return out;
  }
};

// A song of 1300 frames: 2 global windows (1024 each, the last overlapping), 6 local windows.
TEST_F(ClusterGlobalTest, BothPlacementsAndLodgeGenerateGiveTheSameBytes) {
  RealSong song;
  ASSERT_NO_FATAL_FAILURE(MakeRealSong(&song));
  for (const std::string placement : {"coordinator", "workers"}) {
    SCOPED_TRACE("--global-stage " + placement);
    const std::string db = dir_ + "/real-" + placement + ".db";
    Endpoints ep;
    auto coordinator = StartRealCoordinator(&ep, song, db, dir_ + "/out-" + placement,
                                            dir_ + "/real-coordinator-" + placement + ".log",
                                            {"--global-stage", placement});
    ASSERT_FALSE(ep.clients.empty());
    std::vector<std::unique_ptr<Subprocess>> procs;
    for (int i = 0; i < 2; ++i) {
      procs.push_back(StartRealWorker(ep, song, Numbered("r", i),
                                      dir_ + "/real-worker-" + placement + ".log",
                                      {"--threads", std::to_string(i + 1)}));
    }
    const std::string got_dir = dir_ + "/got-" + placement;
    const std::string job = SubmitWaitGet(ep, song, got_dir);
    ASSERT_FALSE(job.empty());
    ASSERT_NO_FATAL_FAILURE(ExpectGotMatchesGenerate(song, got_dir));
    // Where the global windows ran: as worker tasks (attempt rows -1, -2) only with `workers`.
    auto store = coordinator::JobStore::Open(db);
    ASSERT_TRUE(store.ok());
    int global_attempts = 0;
    const std::vector<coordinator::AttemptRow> attempts = *(*store)->LoadAttempts(job);
    for (const auto& at : attempts) global_attempts += at.idx < 0 ? 1 : 0;
    EXPECT_EQ(global_attempts, placement == "workers" ? 2 : 0);
    StopCleanly(*coordinator, procs);
  }
}

TEST_F(ClusterGlobalTest, WorkerKilledDuringAGlobalTaskIsRetriedElsewhere) {
  Endpoints ep;
  auto coordinator = StartCoordinator(&ep, "1", kOnWorkers);
  auto a = StartWorker(ep, "a", -1, "model-a", {"LODGE_FAKE_BLOCK_GLOBAL=0"});
  const std::string job = SubmitSong(ep);
  ASSERT_TRUE(a->ReadLineStartingWith("GLOBAL-STARTED " + job + " 0 1", kStartMs)) << a->output();
  auto b = StartWorker(ep, "b");
  a->Signal(SIGKILL);
  EXPECT_EQ(a->Wait(5000), 128 + SIGKILL);
  auto info = WaitTerminal(ep, job);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
  ExpectGlobalReferenceOutput(*info);
  auto outcomes = Outcomes(job);
  EXPECT_EQ(outcomes[coordinator::GlobalAttemptIdx(0)], (std::vector<std::string>{"lost", "ok"}));
  EXPECT_EQ(outcomes[coordinator::GlobalAttemptIdx(1)], std::vector<std::string>{"ok"});
  for (int w = 0; w < 6; ++w)
    EXPECT_EQ(outcomes[w], std::vector<std::string>{"ok"}) << "window " << w;
}

TEST_F(ClusterGlobalTest, CoordinatorKilledMidGlobalStageResumesWithoutRecomputing) {
  Endpoints ep;
  auto c1 = StartCoordinator(&ep, "1", kOnWorkers);
  // Capacity 1: global window 0 is done and stored before window 1 is dispatched (and blocks).
  auto a = StartWorker(ep, "a", -1, "model-a", {"LODGE_FAKE_BLOCK_GLOBAL=1"});
  const std::string job = SubmitSong(ep);
  ASSERT_TRUE(a->ReadLineStartingWith("GLOBAL-STARTED " + job + " 1 1", kStartMs)) << a->output();
  c1->Signal(SIGKILL);
  EXPECT_EQ(c1->Wait(5000), 128 + SIGKILL);
  a->Signal(SIGKILL);
  Endpoints same = ep;
  auto c2 = StartCoordinator(&same, "2", kOnWorkers);  // same store, same endpoints
  ASSERT_EQ(same.clients, ep.clients);
  auto b = StartWorker(ep, "b");
  auto info = WaitTerminal(ep, job);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
  ExpectGlobalReferenceOutput(*info);
  auto outcomes = Outcomes(job);
  EXPECT_EQ(outcomes[coordinator::GlobalAttemptIdx(0)], std::vector<std::string>{"ok"})
      << "a stored global window was recomputed";
  EXPECT_EQ(outcomes[coordinator::GlobalAttemptIdx(1)],
            (std::vector<std::string>{"interrupted", "ok"}));
}

TEST_F(ClusterGlobalTest, OldStyleWorkerIsNeverSentAGlobalTask) {
  Endpoints ep;
  auto coordinator = StartCoordinator(&ep, "1", kOnWorkers);
  auto old = StartWorker(ep, "old", -1, "model-a", {}, {"--no-global-tasks", "--capacity", "2"});
  const std::string job = SubmitSong(ep);
  auto fresh = StartWorker(ep, "new");
  auto info = WaitTerminal(ep, job);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
  ExpectGlobalReferenceOutput(*info);
  int old_segments = 0, global_attempts = 0;
  for (const auto& at : Attempts(job)) {
    if (at.idx < 0) {
      ++global_attempts;
      EXPECT_EQ(at.worker, "new") << "global window " << -1 - at.idx;
    } else {
      old_segments += at.worker == "old" ? 1 : 0;
    }
  }
  EXPECT_EQ(global_attempts, 2);
  EXPECT_GT(old_segments, 0) << "the old-style worker took no segment: the test shows nothing";
  // Its whole stdout (to EOF): no global task ever started there.
  old->Signal(SIGTERM);
  EXPECT_EQ(old->Wait(10000), 0);
  EXPECT_FALSE(old->ReadLineStartingWith("GLOBAL-STARTED", 2000).has_value());
}

}  // namespace
}  // namespace lodge::testing
