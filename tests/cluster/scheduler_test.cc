// Scheduler, WorkerRegistry and JobStore: the coordinator's state machine with a FakeClock and
// an in-memory or on-disk store; no sockets, no sleeps.
#include "coordinator/scheduler.h"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cstring>
#include <limits>

#include "common/base/file_util.h"
#include "common/pipeline/numerics.h"
#include "coordinator/finish_job.h"
#include "coordinator/job_store.h"
#include "coordinator/worker_registry.h"
#include "tests/cluster/fake_clock.h"
#include "tests/cluster/fake_pipeline.h"
#include "tests/util/test_util.h"

namespace lodge::coordinator {
namespace {

using lodge::testing::FakeBackend;
using lodge::testing::FakeClock;
using lodge::testing::FakeExecutor;
using lodge::testing::FakeSpec;
using std::chrono::milliseconds;

constexpr char kHash[] = "fake:model-a";

class SchedulerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    scratch_ = lodge::testing::ScratchDir();  // (ScratchDir() empties the directory)
    Open(":memory:");
  }
  void Open(const std::string& path, bool allow_mixed_numerics = false) {
    scheduler_.reset();
    store_.reset();
    auto store = JobStore::Open(path);
    ASSERT_TRUE(store.ok()) << store.status().ToString();
    store_ = *std::move(store);
    SchedulerOptions opt;
    opt.segment_deadline = milliseconds(1000);
    opt.max_attempts = 3;
    opt.output_dir = scratch_ + "/out";
    opt.allow_mixed_numerics = allow_mixed_numerics;
    opt.numerics_wait = milliseconds(5000);
    scheduler_ = std::make_unique<Scheduler>(store_.get(), &backend_, &clock_, opt);
  }
  std::string SubmitPlanned(int windows) {
    auto spec = FakeSpec("song", windows * 256, 7);
    auto id = scheduler_->Submit(spec);
    EXPECT_TRUE(id.ok()) << id.status().ToString();
    scheduler_->OnPlanned(*id, backend_.Plan(spec));
    return *id;
  }
  void AddWorker(const std::string& id, const std::string& hash = kHash, int capacity = 1,
                 const std::string& numerics = "") {
    WorkerEntry e;
    e.identity = id;
    e.name = id;
    e.model_hash = hash;
    e.capacity = capacity;
    e.numerics = numerics;
    registry_.Add(e);
  }
  // What the coordinator's background pool does with TakeFinishes(); returns how many.
  int FinishJobs() {
    auto requests = scheduler_->TakeFinishes();
    for (const FinishRequest& r : requests)
      scheduler_->OnFinished(r.job_id, WriteFinishedJob(backend_, r));
    return static_cast<int>(requests.size());
  }
  // A 1-window job whose window is done, its FinishRequest taken (as the pool would) into
  // *requests; returns the job id.
  std::string OneWindowJobToFinish(std::vector<FinishRequest>* requests) {
    const std::string job = SubmitPlanned(1);
    AddWorker("a");
    auto d = scheduler_->AssignWork(registry_);
    EXPECT_EQ(d.size(), 1u);
    if (d.size() == 1) {
      EXPECT_TRUE(scheduler_->OnResult("a", registry_, Compute(d[0].task)).ok());
    }
    *requests = scheduler_->TakeFinishes();
    return job;
  }
  v1::SegmentResult Compute(const v1::SegmentTask& task) {
    return lodge::testing::ComputeResult(executor_, task);
  }

  std::string scratch_;
  FakeClock clock_;
  FakeBackend backend_{kHash};
  FakeExecutor executor_{kHash};
  WorkerRegistry registry_{&clock_, milliseconds(100), 3};
  std::unique_ptr<JobStore> store_;
  std::unique_ptr<Scheduler> scheduler_;
};

TEST_F(SchedulerTest, DispatchesInWindowOrderUpToCapacity) {
  const std::string job = SubmitPlanned(4);
  AddWorker("a", kHash, 2);
  auto d = scheduler_->AssignWork(registry_);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0].task.window_index(), 0);
  EXPECT_EQ(d[1].task.window_index(), 1);
  EXPECT_EQ(d[0].task.job_id(), job);
  EXPECT_EQ(d[0].task.attempt(), 1);
  EXPECT_TRUE(scheduler_->AssignWork(registry_).empty());  // worker full
}

TEST_F(SchedulerTest, WorkerWithOtherModelHashGetsNoSegment) {
  SubmitPlanned(2);
  AddWorker("b", "fake:model-b", 4);
  EXPECT_TRUE(scheduler_->AssignWork(registry_).empty());
  AddWorker("a");
  auto d = scheduler_->AssignWork(registry_);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].worker_identity, "a");
}

TEST_F(SchedulerTest, ResultsCompleteTheJobAndWriteTheOutput) {
  const std::string job = SubmitPlanned(3);
  AddWorker("a", kHash, 3);
  for (auto& d : scheduler_->AssignWork(registry_))
    EXPECT_TRUE(scheduler_->OnResult("a", registry_, Compute(d.task)).ok());
  // All windows done: still running until the outputs are written (off the server thread).
  EXPECT_EQ(scheduler_->Info(job, 3)->state(), v1::JOB_RUNNING);
  EXPECT_EQ(FinishJobs(), 1);
  EXPECT_EQ(FinishJobs(), 0);  // queued once
  auto info = scheduler_->Info(job, 3);
  ASSERT_TRUE(info.ok());
  EXPECT_EQ(info->state(), v1::JOB_SUCCEEDED);
  EXPECT_EQ(info->windows_done(), 3);
  auto bytes = ReadFileBytes(info->output_path());
  ASSERT_TRUE(bytes.ok()) << bytes.status().ToString();
  auto ref = lodge::testing::FakeReference(FakeSpec("song", 3 * 256, 7), kHash);
  ASSERT_TRUE(ref.ok());
  EXPECT_EQ(*bytes, *ref);
  EXPECT_EQ(registry_.Find("a")->busy, 0);
}

TEST_F(SchedulerTest, MissedDeadlineIsRetriedThenFailsTheJobWithAReason) {
  const std::string job = SubmitPlanned(1);
  AddWorker("a");
  for (int attempt = 1; attempt <= 3; ++attempt) {
    auto d = scheduler_->AssignWork(registry_);
    ASSERT_EQ(d.size(), 1u) << "attempt " << attempt;
    EXPECT_EQ(d[0].task.attempt(), attempt);
    clock_.Advance(milliseconds(999));
    scheduler_->ExpireDeadlines();
    EXPECT_TRUE(scheduler_->TakeCancels().empty());
    clock_.Advance(milliseconds(2));
    scheduler_->ExpireDeadlines();
    auto cancels = scheduler_->TakeCancels();
    ASSERT_EQ(cancels.size(), 1u);
    EXPECT_EQ(cancels[0].second.attempt(), attempt);
    // The worker answers the cancel, freeing its slot.
    v1::SegmentResult r;
    r.set_job_id(job);
    r.set_attempt(attempt);
    r.mutable_error()->set_code(v1::CANCELLED);
    EXPECT_TRUE(scheduler_->OnResult("a", registry_, r).ok());
  }
  auto info = scheduler_->Info(job, 1);
  ASSERT_TRUE(info.ok());
  EXPECT_EQ(info->state(), v1::JOB_FAILED);
  EXPECT_EQ(info->error().code(), v1::DEADLINE_EXCEEDED);
  EXPECT_NE(info->error().message().find("window 0 failed after 3 attempt(s)"), std::string::npos)
      << info->error().message();
  EXPECT_EQ(info->retries(), 2);
}

TEST_F(SchedulerTest, NonRetryableWorkerErrorFailsAtOnce) {
  const std::string job = SubmitPlanned(2);
  AddWorker("a");
  auto d = scheduler_->AssignWork(registry_);
  ASSERT_EQ(d.size(), 1u);
  v1::SegmentResult r;
  r.set_job_id(job);
  r.set_window_index(0);
  r.set_attempt(1);
  r.mutable_error()->set_code(v1::INVALID_ARGUMENT);
  r.mutable_error()->set_message("genre 99 out of range");
  EXPECT_TRUE(scheduler_->OnResult("a", registry_, r).ok());
  auto info = scheduler_->Info(job, 1);
  EXPECT_EQ(info->state(), v1::JOB_FAILED);
  EXPECT_NE(info->error().message().find("genre 99"), std::string::npos);
}

TEST_F(SchedulerTest, ResultWithWrongShapeOrNanIsRejectedAndRetried) {
  const std::string job = SubmitPlanned(1);
  AddWorker("a");
  auto d = scheduler_->AssignWork(registry_);
  ASSERT_EQ(d.size(), 1u);
  v1::SegmentResult r = Compute(d[0].task);
  std::string data = r.motion().data();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(data.data(), &nan, sizeof nan);
  r.mutable_motion()->set_data(data);
  EXPECT_TRUE(scheduler_->OnResult("a", registry_, r).ok());
  EXPECT_EQ(scheduler_->Info(job, 1)->state(), v1::JOB_RUNNING);
  d = scheduler_->AssignWork(registry_);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].task.attempt(), 2);
  r = Compute(d[0].task);
  r.mutable_motion()->set_shape(0, 255);
  // A result of another shape than its task's is a lie: the server disconnects the worker.
  EXPECT_EQ(scheduler_->OnResult("a", registry_, r).code(), StatusCode::kPermissionDenied);
  d = scheduler_->AssignWork(registry_);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_TRUE(scheduler_->OnResult("a", registry_, Compute(d[0].task)).ok());
  EXPECT_EQ(FinishJobs(), 1);
  EXPECT_EQ(scheduler_->Info(job, 1)->state(), v1::JOB_SUCCEEDED);
}

TEST_F(SchedulerTest, LostWorkerSegmentsAreRequeuedToAnother) {
  const std::string job = SubmitPlanned(2);
  AddWorker("a", kHash, 2);
  ASSERT_EQ(scheduler_->AssignWork(registry_).size(), 2u);
  registry_.Remove("a");
  scheduler_->OnWorkerLost("a", "lost", "worker a evicted");
  AddWorker("b", kHash, 2);
  auto d = scheduler_->AssignWork(registry_);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0].task.attempt(), 2);
  for (auto& x : d) EXPECT_TRUE(scheduler_->OnResult("b", registry_, Compute(x.task)).ok());
  EXPECT_EQ(FinishJobs(), 1);
  EXPECT_EQ(scheduler_->Info(job, 2)->state(), v1::JOB_SUCCEEDED);
  auto attempts = store_->LoadAttempts(job);
  ASSERT_TRUE(attempts.ok());
  ASSERT_EQ(attempts->size(), 4u);
  EXPECT_EQ((*attempts)[0].outcome, "lost");
  EXPECT_EQ((*attempts)[1].outcome, "ok");
}

TEST_F(SchedulerTest, CancelEndsTheJobAndCancelsRunningSegments) {
  const std::string job = SubmitPlanned(3);
  AddWorker("a");
  ASSERT_EQ(scheduler_->AssignWork(registry_).size(), 1u);
  auto info = scheduler_->Cancel(job, registry_);
  ASSERT_TRUE(info.ok());
  EXPECT_EQ(info->state(), v1::JOB_CANCELLED);
  EXPECT_EQ(scheduler_->TakeCancels().size(), 1u);
  EXPECT_EQ(scheduler_->Cancel("nope", registry_).status().code(), StatusCode::kNotFound);
}

TEST_F(SchedulerTest, CancelWhileOutputsAreWrittenStaysCancelled) {
  std::vector<FinishRequest> requests;
  const std::string job = OneWindowJobToFinish(&requests);
  ASSERT_EQ(requests.size(), 1u);
  EXPECT_EQ(scheduler_->Cancel(job, registry_)->state(), v1::JOB_CANCELLED);
  scheduler_->OnFinished(job, WriteFinishedJob(backend_, requests[0]));
  EXPECT_EQ(scheduler_->Info(job, 1)->state(), v1::JOB_CANCELLED);
}

TEST_F(SchedulerTest, OutputWriteErrorFailsTheJobNamingThePath) {
  std::vector<FinishRequest> requests;
  const std::string job = OneWindowJobToFinish(&requests);
  ASSERT_EQ(requests.size(), 1u);
  // The job's output directory cannot be created: a file stands where it should be.
  ASSERT_TRUE(MakeDirectories(scratch_ + "/out").ok());
  ASSERT_TRUE(WriteFileAtomically(requests[0].dir, std::string("not a directory")).ok());
  scheduler_->OnFinished(job, WriteFinishedJob(backend_, requests[0]));
  auto info = scheduler_->Info(job, 1);
  EXPECT_EQ(info->state(), v1::JOB_FAILED);
  EXPECT_NE(info->error().message().find(requests[0].dir), std::string::npos)
      << info->error().message();
  EXPECT_NE(info->error().message().find("stitching"), std::string::npos)
      << info->error().message();
}

TEST_F(SchedulerTest, RecoverResumesWithoutRecomputingDoneWindows) {
  const std::string path = scratch_ + "/jobs.db";
  Open(path);
  const std::string job = SubmitPlanned(4);
  AddWorker("a", kHash, 3);
  auto d = scheduler_->AssignWork(registry_);
  ASSERT_EQ(d.size(), 3u);
  EXPECT_TRUE(scheduler_->OnResult("a", registry_, Compute(d[0].task)).ok());
  EXPECT_TRUE(scheduler_->OnResult("a", registry_, Compute(d[1].task)).ok());
  // "Crash": reopen the store with a fresh scheduler; window 2 was running.
  Open(path);
  auto to_plan = scheduler_->Recover();
  ASSERT_TRUE(to_plan.ok()) << to_plan.status().ToString();
  EXPECT_TRUE(to_plan->empty());
  WorkerRegistry fresh(&clock_, milliseconds(100), 3);
  WorkerEntry e;
  e.identity = "b";
  e.model_hash = kHash;
  e.capacity = 4;
  fresh.Add(e);
  auto again = scheduler_->AssignWork(fresh);
  ASSERT_EQ(again.size(), 2u);
  EXPECT_EQ(again[0].task.window_index(), 2);
  EXPECT_EQ(again[0].task.attempt(), 2);
  EXPECT_EQ(again[1].task.window_index(), 3);
  EXPECT_EQ(again[1].task.attempt(), 1);
  for (auto& x : again) EXPECT_TRUE(scheduler_->OnResult("b", fresh, Compute(x.task)).ok());
  EXPECT_EQ(FinishJobs(), 1);
  auto info = scheduler_->Info(job, 4);
  EXPECT_EQ(info->state(), v1::JOB_SUCCEEDED);
  auto attempts = store_->LoadAttempts(job);
  ASSERT_EQ(attempts->size(), 5u);  // windows 0, 1 once; window 2 lost + ok; window 3 once
  EXPECT_EQ((*attempts)[2].outcome, "interrupted");
  EXPECT_EQ((*attempts)[2].reason, "coordinator restarted");
  auto bytes = ReadFileBytes(info->output_path());
  auto ref = lodge::testing::FakeReference(FakeSpec("song", 4 * 256, 7), kHash);
  ASSERT_TRUE(bytes.ok() && ref.ok());
  EXPECT_EQ(*bytes, *ref);
}

TEST_F(SchedulerTest, ACrashWhileOutputsAreWrittenRewritesThemAfterRecover) {
  const std::string path = scratch_ + "/jobs.db";
  Open(path);
  const std::string job = SubmitPlanned(2);
  AddWorker("a", kHash, 2);
  for (auto& d : scheduler_->AssignWork(registry_))
    EXPECT_TRUE(scheduler_->OnResult("a", registry_, Compute(d.task)).ok());
  ASSERT_EQ(scheduler_->TakeFinishes().size(), 1u);  // handed to the pool; the process dies
  Open(path);
  auto to_plan = scheduler_->Recover();
  ASSERT_TRUE(to_plan.ok()) << to_plan.status().ToString();
  EXPECT_EQ(scheduler_->Info(job, 2)->state(), v1::JOB_RUNNING);
  EXPECT_EQ(FinishJobs(), 1);
  auto info = scheduler_->Info(job, 2);
  ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED);
  auto ref = lodge::testing::FakeReference(FakeSpec("song", 2 * 256, 7), kHash);
  auto bytes = ReadFileBytes(info->output_path());
  ASSERT_TRUE(bytes.ok() && ref.ok());
  EXPECT_EQ(*bytes, *ref);
}

// JobInfo.started_unix: the first global stage's start, kept by a second stage and by a
// restart (it is in the store), gone with the job.
TEST_F(SchedulerTest, StartTimeIsStoredKeptAfterARestartAndDeletedWithTheJob) {
  const std::string path = scratch_ + "/jobs.db";
  Open(path);
  auto spec = FakeSpec("song", 2 * 256, 7);
  auto id = scheduler_->Submit(spec);
  ASSERT_TRUE(id.ok()) << id.status().ToString();
  EXPECT_EQ(scheduler_->Info(*id, 1)->started_unix(), 0);  // not started yet
  clock_.Advance(milliseconds(1500));
  const double start = clock_.WallSeconds();
  ASSERT_TRUE(scheduler_->PlanStarted(*id, start).ok());
  EXPECT_EQ(scheduler_->Info(*id, 1)->started_unix(), start);
  ASSERT_TRUE(scheduler_->PlanStarted(*id, start + 60).ok());  // a second stage (or retry)
  EXPECT_EQ(scheduler_->Info(*id, 1)->started_unix(), start);
  scheduler_->OnPlanned(*id, backend_.Plan(spec));
  EXPECT_EQ(scheduler_->Info(*id, 1)->state(), v1::JOB_RUNNING);
  auto row = store_->LoadJob(*id);
  ASSERT_TRUE(row.ok()) << row.status().ToString();
  EXPECT_EQ(row->started_unix, start);
  EXPECT_EQ(row->plan_attempts, 2);

  Open(path);  // a coordinator restart while the job runs
  ASSERT_TRUE(scheduler_->Recover().ok());
  auto info = scheduler_->Info(*id, 1);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_EQ(info->state(), v1::JOB_RUNNING);
  EXPECT_EQ(info->started_unix(), start);
  EXPECT_GT(info->started_unix(), info->created_unix());

  ASSERT_TRUE(scheduler_->Cancel(*id, registry_).ok());
  ASSERT_TRUE(scheduler_->Delete(*id).ok());
  EXPECT_EQ(scheduler_->Info(*id, 1).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(store_->LoadJob(*id).status().code(), StatusCode::kNotFound);
}

TEST_F(SchedulerTest, RejectsBadSpecs) {
  v1::JobSpec spec;
  EXPECT_EQ(scheduler_->Submit(spec).status().code(), StatusCode::kInvalidArgument);
  spec = FakeSpec("s", 256, 1);
  spec.set_genre(16);
  EXPECT_EQ(scheduler_->Submit(spec).status().code(), StatusCode::kInvalidArgument);
}

TEST_F(SchedulerTest, PlanErrorFailsTheJob) {
  auto spec = FakeSpec("short", 100, 1);
  auto id = scheduler_->Submit(spec);
  ASSERT_TRUE(id.ok());
  scheduler_->OnPlanned(*id, backend_.Plan(spec));
  auto info = scheduler_->Info(*id, 0);
  EXPECT_EQ(info->state(), v1::JOB_FAILED);
  EXPECT_EQ(info->error().code(), v1::FAILED_PRECONDITION);
}

TEST(WorkerRegistryTest, WorkerSilentForLivenessIntervalsIsExpired) {
  FakeClock clock;
  WorkerRegistry reg(&clock, milliseconds(100), 3);
  WorkerEntry e;
  e.identity = "a";
  reg.Add(e);
  clock.Advance(milliseconds(250));
  reg.Touch("a");
  clock.Advance(milliseconds(300));
  EXPECT_TRUE(reg.Expired().empty());
  clock.Advance(milliseconds(1));
  ASSERT_EQ(reg.Expired().size(), 1u);
  EXPECT_EQ(reg.Expired()[0], "a");
}

TEST(WorkerRegistryTest, HeartbeatDueAfterAnIntervalWithoutSending) {
  FakeClock clock;
  WorkerRegistry reg(&clock, milliseconds(100), 3);
  WorkerEntry e;
  e.identity = "a";
  reg.Add(e);
  clock.Advance(milliseconds(99));
  EXPECT_TRUE(reg.DueForHeartbeat().empty());
  clock.Advance(milliseconds(1));
  EXPECT_EQ(reg.DueForHeartbeat().size(), 1u);
  reg.MarkSent("a");
  EXPECT_TRUE(reg.DueForHeartbeat().empty());
}

TEST(JobStoreTest, ReopensWithEverythingAndRejectsAForeignFile) {
  const std::string path = lodge::testing::ScratchDir() + "/store.db";
  {
    auto s = JobStore::Open(path);
    ASSERT_TRUE(s.ok());
    JobRow j;
    j.id = "j1";
    j.song = "x";
    j.spec = std::string("\0\1", 2);
    j.created_unix = 5;
    ASSERT_TRUE((*s)->CreateJob(j).ok());
    ASSERT_TRUE((*s)->SavePlan("j1", "plan", {"t0", "t1"}).ok());
    ASSERT_TRUE((*s)->StartAttempt("j1", 0, 1, "w", 6).ok());
    ASSERT_TRUE((*s)->SaveResult("j1", 0, 1, "m0", 0.5, 7).ok());
  }
  auto s = JobStore::Open(path);
  ASSERT_TRUE(s.ok());
  auto jobs = (*s)->LoadJobs(true);
  ASSERT_TRUE(jobs.ok());
  ASSERT_EQ(jobs->size(), 1u);
  EXPECT_EQ((*jobs)[0].spec, std::string("\0\1", 2));
  EXPECT_EQ((*jobs)[0].state, StoredJobState::kRunning);
  auto wins = (*s)->LoadWindows("j1");
  ASSERT_EQ(wins->size(), 2u);
  EXPECT_TRUE((*wins)[0].done);
  EXPECT_FALSE((*wins)[1].done);
  EXPECT_EQ((*wins)[0].attempts, 1);
  EXPECT_EQ((*(*s)->LoadResults("j1"))[0], "m0");
  EXPECT_EQ((*s)->LoadJob("nope").status().code(), StatusCode::kNotFound);

  const std::string junk = lodge::testing::ScratchDir() + "/junk.db";
  ASSERT_TRUE(WriteFileAtomically(junk, std::string(4096, 'x')).ok());
  auto bad = JobStore::Open(junk);
  EXPECT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find(junk), std::string::npos) << bad.status().ToString();
}

// A version-2 store of an older build has no jobs.started_unix: opening it adds the column.
TEST(JobStoreTest, AStoreWithoutStartedUnixGainsTheColumn) {
  const std::string path = lodge::testing::ScratchDir() + "/old.db";
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  const char* old_schema =
      "CREATE TABLE jobs(id TEXT PRIMARY KEY, song TEXT NOT NULL, state INTEGER NOT NULL, "
      "spec BLOB NOT NULL, plan BLOB, num_windows INTEGER NOT NULL DEFAULT 0, "
      "error_code INTEGER NOT NULL DEFAULT 0, error_message TEXT NOT NULL DEFAULT '', "
      "created_unix REAL NOT NULL, finished_unix REAL NOT NULL DEFAULT 0, "
      "output_path TEXT NOT NULL DEFAULT '', plan_attempts INTEGER NOT NULL DEFAULT 0);"
      "INSERT INTO jobs(id, song, state, spec, created_unix) VALUES('j1', 'x', 1, '', 5);"
      "PRAGMA user_version=2;";
  EXPECT_EQ(sqlite3_exec(db, old_schema, nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  auto s = JobStore::Open(path);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  auto job = (*s)->LoadJob("j1");
  ASSERT_TRUE(job.ok()) << job.status().ToString();
  EXPECT_EQ(job->started_unix, 0);
  ASSERT_TRUE((*s)->CountPlanAttempt("j1", 9).ok());
  EXPECT_EQ((*s)->LoadJob("j1")->started_unix, 9);
  EXPECT_EQ((*s)->LoadJob("j1")->plan_attempts, 1);
}

// ---- Numerics fingerprints (coordinator/numerics_pin.h) ------------------------------------

constexpr char kNumericsA[] = "isa=avx512f+avx2+fma;precision=fp32;libs=a";
constexpr char kNumericsB[] = "isa=sse4.2;precision=fp32;libs=a";

// The dispatches' worker identities.
std::vector<std::string> Workers(const std::vector<Dispatch>& d) {
  std::vector<std::string> out;
  for (const Dispatch& x : d) out.push_back(x.worker_identity);
  return out;
}

TEST_F(SchedulerTest, OneJobsWindowsStayOnTheFirstWorkersNumerics) {
  const std::string job = SubmitPlanned(4);
  AddWorker("a", kHash, 1, kNumericsA);
  AddWorker("b", kHash, 2, kNumericsB);
  // Window 0 goes to a (equally free, first by identity) and pins the job to A: b's free
  // slots take none of its windows, each next window waits for a.
  for (int i = 0; i < 4; ++i) {
    auto d = scheduler_->AssignWork(registry_);
    ASSERT_EQ(Workers(d), std::vector<std::string>{"a"}) << "window " << i;
    EXPECT_EQ(d[0].task.window_index(), i);
    EXPECT_TRUE(scheduler_->OnResult("a", registry_, Compute(d[0].task)).ok());
  }
  auto info = scheduler_->Info(job, registry_.TotalCapacity());
  ASSERT_TRUE(info.ok());
  EXPECT_EQ(info->windows_done(), 4);
  // Recorded: the workers' numerics, and the coordinator's (the backend's) for the global stage.
  EXPECT_EQ(
      std::vector<std::string>(info->window_numerics().begin(), info->window_numerics().end()),
      std::vector<std::string>{kNumericsA});
  EXPECT_EQ(info->global_numerics(), backend_.numerics());
  EXPECT_EQ(registry_.Find("b")->segments_done, 0);
}

TEST_F(SchedulerTest, AnotherJobUsesWorkersThePinnedJobCannot) {
  const std::string first = SubmitPlanned(3);
  AddWorker("a", kHash, 1, kNumericsA);
  auto d = scheduler_->AssignWork(registry_);
  ASSERT_EQ(Workers(d), std::vector<std::string>{"a"});  // first is pinned to A
  const std::string second = SubmitPlanned(1);
  AddWorker("b", kHash, 1, kNumericsB);
  d = scheduler_->AssignWork(registry_);
  // first's window 1 waits for A; second's window is not blocked behind it.
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].worker_identity, "b");
  EXPECT_EQ(d[0].task.job_id(), second);
}

TEST_F(SchedulerTest, MixedNumericsOnlyWithTheFlag) {
  Open(":memory:", /*allow_mixed_numerics=*/true);
  const std::string job = SubmitPlanned(2);
  AddWorker("a", kHash, 1, kNumericsA);
  AddWorker("b", kHash, 1, kNumericsB);
  auto d = scheduler_->AssignWork(registry_);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_NE(d[0].worker_identity, d[1].worker_identity);
  for (const Dispatch& x : d) {
    EXPECT_TRUE(scheduler_->OnResult(x.worker_identity, registry_, Compute(x.task)).ok());
  }
  auto info = scheduler_->Info(job, registry_.TotalCapacity());
  ASSERT_TRUE(info.ok());
  EXPECT_EQ(
      std::vector<std::string>(info->window_numerics().begin(), info->window_numerics().end()),
      (std::vector<std::string>{kNumericsA, kNumericsB}));  // sorted
}

TEST_F(SchedulerTest, WorkerWithoutNumericsIsItsOwnUnknownFingerprint) {
  SubmitPlanned(2);
  AddWorker("old", kHash, 1, "");
  AddWorker("new", kHash, 1, kNumericsA);
  auto d = scheduler_->AssignWork(registry_);
  ASSERT_EQ(d.size(), 1u);                 // "" and A are different fingerprints: one of them waits
  EXPECT_EQ(d[0].worker_identity, "new");  // least busy, then identity order
  EXPECT_TRUE(scheduler_->AssignWork(registry_).empty());
}

TEST_F(SchedulerTest, JobWaitingForItsNumericsSaysSoAfterTheWait) {
  const std::string job = SubmitPlanned(2);
  AddWorker("a", kHash, 1, kNumericsA);
  auto d = scheduler_->AssignWork(registry_);
  ASSERT_EQ(d.size(), 1u);
  // Window 0 computed on A.
  EXPECT_TRUE(scheduler_->OnResult("a", registry_, Compute(d[0].task)).ok());
  registry_.Remove("a");
  scheduler_->OnWorkerLost("a", "lost", "worker a evicted");
  AddWorker("b", kHash, 1, kNumericsB);
  EXPECT_TRUE(scheduler_->AssignWork(registry_).empty());  // window 1 must not run on B
  clock_.Advance(milliseconds(4999));
  EXPECT_EQ(scheduler_->Info(job, 1)->waiting(), "");
  clock_.Advance(milliseconds(2));
  const std::string waiting = scheduler_->Info(job, 1)->waiting();
  EXPECT_NE(
      waiting.find("no connected worker has numerics " + pipeline::NumericsFingerprint(kNumericsA)),
      std::string::npos)
      << waiting;
  EXPECT_NE(waiting.find("--allow-mixed-numerics"), std::string::npos) << waiting;
  // A worker with A's numerics comes back: the job runs on and the note goes.
  AddWorker("a2", kHash, 1, kNumericsA);
  d = scheduler_->AssignWork(registry_);
  ASSERT_EQ(Workers(d), std::vector<std::string>{"a2"});
  EXPECT_EQ(scheduler_->Info(job, 2)->waiting(), "");
}

TEST_F(SchedulerTest, PinIsReleasedWhenNothingOfTheJobWasComputed) {
  SubmitPlanned(2);
  AddWorker("a", kHash, 1, kNumericsA);
  ASSERT_EQ(scheduler_->AssignWork(registry_).size(), 1u);
  registry_.Remove("a");
  scheduler_->OnWorkerLost("a", "lost", "worker a evicted");  // before delivering anything
  AddWorker("b", kHash, 2, kNumericsB);
  EXPECT_EQ(Workers(scheduler_->AssignWork(registry_)), (std::vector<std::string>{"b", "b"}));
}

}  // namespace
}  // namespace lodge::coordinator
