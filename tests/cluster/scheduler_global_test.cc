// The scheduler with the global stage on workers (SchedulerOptions.global_on_workers,
// proto/README.md §5.7): FakeClock, fake backend and executor, no sockets, no sleeps.
#include <gtest/gtest.h>

#include <cstring>
#include <limits>
#include <set>

#include "common/base/file_util.h"
#include "coordinator/finish_job.h"
#include "coordinator/job_store.h"
#include "coordinator/scheduler.h"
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
constexpr int kFrames = 6 * 256;  // 2 global windows, 6 segments

class GlobalSchedulerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    scratch_ = lodge::testing::ScratchDir();
    Open(scratch_ + "/jobs.db");
  }
  void Open(const std::string& path) {
    scheduler_.reset();
    store_.reset();
    auto store = JobStore::Open(path);
    ASSERT_TRUE(store.ok()) << store.status().ToString();
    store_ = *std::move(store);
    SchedulerOptions opt;
    opt.segment_deadline = milliseconds(1000);
    opt.output_dir = scratch_ + "/out";
    opt.global_on_workers = true;
    scheduler_ = std::make_unique<Scheduler>(store_.get(), &backend_, &clock_, opt);
  }
  // Submits a 2-global-window song and hands PlanGlobal's tasks to the scheduler.
  std::string Submit() {
    auto id = scheduler_->Submit(spec_);
    EXPECT_TRUE(id.ok()) << id.status().ToString();
    scheduler_->OnGlobalPlanned(*id, backend_.PlanGlobal(spec_));
    return *id;
  }
  void AddWorker(WorkerRegistry& registry, const std::string& id, bool global, int capacity = 2,
                 const std::string& numerics = "n1") {
    WorkerEntry e;
    e.identity = e.name = id;
    e.model_hash = kHash;
    e.capacity = capacity;
    e.global_tasks = global;
    e.numerics = numerics;
    registry.Add(e);
  }
  v1::GlobalResult ComputeGlobal(const v1::GlobalTask& task) {
    std::atomic<bool> no{false};
    auto motion = executor_.RunGlobal(task, 1, no);
    EXPECT_TRUE(motion.ok()) << motion.status().ToString();
    v1::GlobalResult r;
    r.set_job_id(task.job_id());
    r.set_window_index(task.window_index());
    r.set_attempt(task.attempt());
    *r.mutable_motion() = *motion;
    return r;
  }
  v1::SegmentResult Compute(const v1::SegmentTask& task) {
    return lodge::testing::ComputeResult(executor_, task);
  }
  // What the server's plan pool does with TakeGlobalBuilds(); returns how many.
  int BuildSegments() {
    auto builds = scheduler_->TakeGlobalBuilds();
    for (const GlobalBuild& b : builds)
      scheduler_->OnPlanned(b.job_id, backend_.PlanFromGlobal(b.spec, b.motions));
    return static_cast<int>(builds.size());
  }
  // Runs every dispatch on its worker until nothing is left; then writes the outputs.
  void RunToTheEnd(WorkerRegistry& registry) {
    for (int turn = 0; turn < 100; ++turn) {
      auto work = scheduler_->AssignWork(registry);
      const int built = BuildSegments();
      if (work.empty() && built == 0) break;
      for (Dispatch& d : work) {
        Status st = d.global ? scheduler_->OnGlobalResult(d.worker_identity, registry,
                                                          ComputeGlobal(*d.global))
                             : scheduler_->OnResult(d.worker_identity, registry, Compute(d.task));
        EXPECT_TRUE(st.ok()) << st.ToString();
      }
    }
    for (const FinishRequest& r : scheduler_->TakeFinishes()) {
      scheduler_->OnFinished(r.job_id, WriteFinishedJob(backend_, r));
    }
  }
  void ExpectMatchesReference(const std::string& job) {
    auto info = scheduler_->Info(job, 4);
    ASSERT_TRUE(info.ok());
    ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
    auto bytes = ReadFileBytes(info->output_path());
    auto ref = lodge::testing::FakeGlobalReference(spec_, kHash);
    ASSERT_TRUE(bytes.ok() && ref.ok());
    EXPECT_EQ(*bytes, *ref);
    auto plain = lodge::testing::FakeReference(spec_, kHash);
    ASSERT_TRUE(plain.ok());
    EXPECT_NE(*bytes, *plain) << "the global motions must reach the segments";
  }
  // Attempts of global window g (attempts-table idx -1 - g).
  std::vector<AttemptRow> GlobalAttempts(const std::string& job, int g) {
    std::vector<AttemptRow> out;
    const std::vector<AttemptRow> all = *store_->LoadAttempts(job);
    for (const AttemptRow& a : all) {
      if (a.idx == GlobalAttemptIdx(g)) out.push_back(a);
    }
    return out;
  }

  std::string scratch_;
  FakeClock clock_;
  FakeBackend backend_{kHash};
  FakeExecutor executor_{kHash};
  WorkerRegistry registry_{&clock_, milliseconds(100), 3};
  std::unique_ptr<JobStore> store_;
  std::unique_ptr<Scheduler> scheduler_;
  v1::JobSpec spec_ = FakeSpec("song", kFrames, 7);
};

TEST_F(GlobalSchedulerTest, GlobalWindowsGoOnlyToWorkersWithTheCapability) {
  const std::string job = Submit();
  AddWorker(registry_, "old", /*global=*/false, 4);
  EXPECT_TRUE(scheduler_->AssignWork(registry_).empty()) << "an old-style worker got a global task";
  EXPECT_EQ(scheduler_->Info(job, 4)->state(), v1::JOB_QUEUED);
  AddWorker(registry_, "new", /*global=*/true, 1);
  auto d = scheduler_->AssignWork(registry_);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].worker_identity, "new");
  ASSERT_TRUE(d[0].global.has_value());
  EXPECT_EQ(d[0].global->window_index(), 0);
  EXPECT_EQ(d[0].global->attempt(), 1);
  EXPECT_EQ(d[0].global->job_id(), job);
  EXPECT_EQ(d[0].global->noise().batch_size(), 2);
  ASSERT_TRUE(scheduler_->OnGlobalResult("new", registry_, ComputeGlobal(*d[0].global)).ok());
  RunToTheEnd(registry_);
  // The segments then went to both workers (same numerics), the global windows only to "new".
  std::set<std::string> segment_workers;
  const std::vector<AttemptRow> attempts = *store_->LoadAttempts(job);
  for (const AttemptRow& a : attempts) {
    if (a.idx < 0)
      EXPECT_EQ(a.worker, "new");
    else
      segment_workers.insert(a.worker);
  }
  EXPECT_EQ(segment_workers, (std::set<std::string>{"new", "old"}));
  ExpectMatchesReference(job);
}

TEST_F(GlobalSchedulerTest, ForgedOrMalformedGlobalResultsAreLies) {
  const std::string job = Submit();
  AddWorker(registry_, "a", true, 1);
  AddWorker(registry_, "b", true, 1);
  auto d = scheduler_->AssignWork(registry_);
  ASSERT_EQ(d.size(), 2u);
  const Dispatch& to_a = d[0].worker_identity == "a" ? d[0] : d[1];
  const Dispatch& to_b = d[0].worker_identity == "a" ? d[1] : d[0];
  const v1::GlobalResult good = ComputeGlobal(*to_a.global);
  // From the wrong worker: b was not sent a's attempt.
  Status forged = scheduler_->OnGlobalResult("b", registry_, good);
  EXPECT_EQ(forged.code(), StatusCode::kPermissionDenied);
  EXPECT_NE(forged.message().find("which was not sent to it"), std::string::npos)
      << forged.ToString();
  // The right worker, a wrong attempt number.
  v1::GlobalResult other_attempt = good;
  other_attempt.set_attempt(7);
  EXPECT_EQ(scheduler_->OnGlobalResult("a", registry_, other_attempt).code(),
            StatusCode::kPermissionDenied);
  // A segment result naming the global attempt: another task kind, never sent.
  v1::SegmentResult as_segment;
  as_segment.set_job_id(job);
  as_segment.set_window_index(good.window_index());
  as_segment.set_attempt(good.attempt());
  *as_segment.mutable_motion() = good.motion();
  EXPECT_EQ(scheduler_->OnResult("a", registry_, as_segment).code(), StatusCode::kPermissionDenied);
  // A result of the wrong shape from the right worker is a lie too.
  v1::GlobalResult wrong_shape = good;
  wrong_shape.mutable_motion()->set_shape(0, 9);
  Status malformed = scheduler_->OnGlobalResult("a", registry_, wrong_shape);
  EXPECT_EQ(malformed.code(), StatusCode::kPermissionDenied);
  EXPECT_NE(malformed.message().find("global result motion"), std::string::npos)
      << malformed.ToString();
  // The window was requeued (attempt 2) and the job finishes with the reference bytes.
  auto g = GlobalAttempts(job, to_a.global->window_index());
  ASSERT_EQ(g.size(), 1u);
  EXPECT_EQ(g[0].outcome, "failed");
  ASSERT_TRUE(scheduler_->OnGlobalResult("b", registry_, ComputeGlobal(*to_b.global)).ok());
  RunToTheEnd(registry_);
  ExpectMatchesReference(job);
}

TEST_F(GlobalSchedulerTest, NanGlobalResultIsRetriedAndALostWorkersTaskRunsElsewhere) {
  const std::string job = Submit();
  AddWorker(registry_, "a", true, 1);
  AddWorker(registry_, "b", true, 1);
  auto d = scheduler_->AssignWork(registry_);
  ASSERT_EQ(d.size(), 2u);
  v1::GlobalResult nan = ComputeGlobal(*d[0].global);
  float bad = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(nan.mutable_motion()->mutable_data()->data(), &bad, sizeof bad);
  EXPECT_TRUE(scheduler_->OnGlobalResult(d[0].worker_identity, registry_, nan).ok());
  scheduler_->OnWorkerLost(d[1].worker_identity, "lost", "test: worker killed");
  registry_.Remove(d[1].worker_identity);
  RunToTheEnd(registry_);
  EXPECT_EQ(GlobalAttempts(job, d[0].global->window_index()).size(), 2u);
  auto lost = GlobalAttempts(job, d[1].global->window_index());
  ASSERT_EQ(lost.size(), 2u);
  EXPECT_EQ(lost[0].outcome, "lost");
  EXPECT_EQ(lost[1].outcome, "ok");
  ExpectMatchesReference(job);
}

TEST_F(GlobalSchedulerTest, RecoverKeepsStoredGlobalResultsAndRunsOnlyTheRest) {
  const std::string job = Submit();
  AddWorker(registry_, "a", true, 2);
  auto d = scheduler_->AssignWork(registry_);
  ASSERT_EQ(d.size(), 2u);
  ASSERT_TRUE(scheduler_->OnGlobalResult("a", registry_, ComputeGlobal(*d[0].global)).ok());
  // "Crash" with global window 1 running; the job is still QUEUED, so it is planned again.
  Open(scratch_ + "/jobs.db");
  auto to_plan = scheduler_->Recover();
  ASSERT_TRUE(to_plan.ok()) << to_plan.status().ToString();
  ASSERT_EQ(*to_plan, std::vector<std::string>{job});
  scheduler_->OnGlobalPlanned(job, backend_.PlanGlobal(*scheduler_->SpecOf(job)));
  WorkerRegistry fresh(&clock_, milliseconds(100), 3);
  AddWorker(fresh, "b", true, 4);
  auto again = scheduler_->AssignWork(fresh);
  ASSERT_EQ(again.size(), 1u) << "a stored global window was dispatched again";
  ASSERT_TRUE(again[0].global.has_value());
  EXPECT_EQ(again[0].global->window_index(), 1);
  EXPECT_EQ(again[0].global->attempt(), 2);
  ASSERT_TRUE(scheduler_->OnGlobalResult("b", fresh, ComputeGlobal(*again[0].global)).ok());
  RunToTheEnd(fresh);
  ASSERT_EQ(GlobalAttempts(job, 0).size(), 1u);
  auto g1 = GlobalAttempts(job, 1);
  ASSERT_EQ(g1.size(), 2u);
  EXPECT_EQ(g1[0].outcome, "interrupted");
  ExpectMatchesReference(job);
}

TEST_F(GlobalSchedulerTest, OneNumericsPinCoversTheGlobalWindowsAndTheSegments) {
  const std::string job = Submit();
  AddWorker(registry_, "a", true, 1, "n1");
  auto d = scheduler_->AssignWork(registry_);
  ASSERT_EQ(d.size(), 1u);
  AddWorker(registry_, "other", true, 8, "n2");
  EXPECT_TRUE(scheduler_->AssignWork(registry_).empty()) << "pinned to n1";
  ASSERT_TRUE(scheduler_->OnGlobalResult("a", registry_, ComputeGlobal(*d[0].global)).ok());
  RunToTheEnd(registry_);
  const std::vector<AttemptRow> attempts = *store_->LoadAttempts(job);
  for (const AttemptRow& a : attempts) EXPECT_EQ(a.worker, "a") << "window " << a.idx;
  auto info = scheduler_->Info(job, 1);
  EXPECT_EQ(info->global_numerics(), "n1");
  ASSERT_EQ(info->window_numerics_size(), 1);
  EXPECT_EQ(info->window_numerics(0), "n1");
  ExpectMatchesReference(job);
}

TEST_F(GlobalSchedulerTest, CancelDuringTheGlobalStageCancelsTheGlobalTasks) {
  const std::string job = Submit();
  AddWorker(registry_, "a", true, 2);
  ASSERT_EQ(scheduler_->AssignWork(registry_).size(), 2u);
  auto info = scheduler_->Cancel(job, registry_);
  ASSERT_TRUE(info.ok());
  EXPECT_EQ(info->state(), v1::JOB_CANCELLED);
  auto cancels = scheduler_->TakeCancels();
  ASSERT_EQ(cancels.size(), 2u);
  for (const auto& [worker, ref] : cancels) {
    EXPECT_EQ(worker, "a");
    EXPECT_EQ(ref.kind(), v1::TASK_GLOBAL);
  }
}

}  // namespace
}  // namespace lodge::coordinator
