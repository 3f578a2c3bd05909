// The coordinator's structures that bench/cluster_sim made O(log n) per loop turn (issue 16):
// the WorkerRegistry's load / liveness indexes, the Scheduler's deadline index, and the
// JobStore's per-tick batch. Each test pins the behaviour the O(N) scans had. FakeClock, no
// sockets, no sleeps.
#include <gtest/gtest.h>

#include "common/base/file_util.h"
#include "coordinator/job_store.h"
#include "coordinator/scheduler.h"
#include "coordinator/worker_registry.h"
#include "tests/cluster/fake_clock.h"
#include "tests/cluster/fake_pipeline.h"
#include "tests/util/test_util.h"

namespace lodge::coordinator {
namespace {

using lodge::testing::FakeClock;
using std::chrono::milliseconds;

constexpr char kHash[] = "fake:model-a";

WorkerEntry Entry(const std::string& id, int capacity, const std::string& hash = kHash) {
  WorkerEntry e;
  e.identity = id;
  e.name = id;
  e.model_hash = hash;
  e.capacity = capacity;
  return e;
}

std::string PickedId(WorkerRegistry& reg, const std::string& hash = kHash) {
  WorkerEntry* w = reg.PickFree(hash);
  return w == nullptr ? "none" : w->identity;
}

TEST(WorkerRegistryIndexTest, PicksTheLeastLoadedFreeWorkerTiesByIdentity) {
  FakeClock clock;
  WorkerRegistry reg(&clock, milliseconds(100), 3);
  reg.Add(Entry("c", 4));
  reg.Add(Entry("a", 2));
  reg.Add(Entry("b", 1));
  reg.Add(Entry("z", 8, "fake:other-model"));
  EXPECT_EQ(reg.TotalCapacity(), 15);
  EXPECT_EQ(PickedId(reg), "a");                // all idle: identity order
  reg.AddOutstanding(*reg.Find("a"), "j/0/1");  // a 1/2
  EXPECT_EQ(PickedId(reg), "b");                // b, c idle
  reg.AddOutstanding(*reg.Find("b"), "j/1/1");  // b full
  EXPECT_EQ(PickedId(reg), "c");
  reg.AddOutstanding(*reg.Find("c"), "j/2/1");  // c 1/4 < a 1/2
  EXPECT_EQ(PickedId(reg), "c");
  reg.AddOutstanding(*reg.Find("c"), "j/3/1");  // c 2/4 == a 1/2: identity order
  EXPECT_EQ(PickedId(reg), "a");
  EXPECT_FALSE(reg.TakeOutstanding(*reg.Find("b"), "j/9/1"));  // never sent to b: frees nothing
  EXPECT_EQ(reg.Find("b")->busy, 1);
  EXPECT_TRUE(reg.TakeOutstanding(*reg.Find("b"), "j/1/1"));
  EXPECT_EQ(PickedId(reg), "b");
  EXPECT_EQ(PickedId(reg, "fake:other-model"), "z");
  EXPECT_EQ(PickedId(reg, "fake:unknown"), "none");
  // Every worker of the model full: none.
  reg.AddOutstanding(*reg.Find("b"), "j/4/1");
  reg.AddOutstanding(*reg.Find("a"), "j/5/1");
  reg.AddOutstanding(*reg.Find("c"), "j/6/1");
  reg.AddOutstanding(*reg.Find("c"), "j/7/1");
  EXPECT_EQ(PickedId(reg), "none");
  // Re-registration replaces the entry (its outstanding attempts are gone), removal drops it.
  reg.Add(Entry("c", 1));
  EXPECT_EQ(reg.TotalCapacity(), 12);
  EXPECT_EQ(reg.Find("c")->busy, 0);
  EXPECT_EQ(PickedId(reg), "c");
  EXPECT_TRUE(reg.Has(kHash, ""));
  reg.Remove("c");
  reg.Remove("c");  // twice: nothing
  EXPECT_EQ(reg.TotalCapacity(), 11);
  EXPECT_EQ(PickedId(reg), "none");
  reg.Remove("a");
  reg.Remove("b");
  EXPECT_FALSE(reg.Has(kHash, ""));
  EXPECT_TRUE(reg.Has("fake:other-model", ""));
}

TEST(WorkerRegistryIndexTest, ExpiryAndHeartbeatsFollowEachWorkersOwnTimes) {
  FakeClock clock;
  WorkerRegistry reg(&clock, milliseconds(100), 3);
  reg.Add(Entry("b", 1));
  clock.Advance(milliseconds(50));
  reg.Add(Entry("a", 1));
  clock.Advance(milliseconds(50));  // b: 100 ms since sent, a: 50
  EXPECT_EQ(reg.DueForHeartbeat(), std::vector<std::string>{"b"});
  reg.MarkSent("b");
  EXPECT_TRUE(reg.DueForHeartbeat().empty());
  clock.Advance(milliseconds(50));
  EXPECT_EQ(reg.DueForHeartbeat(), std::vector<std::string>{"a"});
  clock.Advance(milliseconds(50));  // both due: identity order
  EXPECT_EQ(reg.DueForHeartbeat(), (std::vector<std::string>{"a", "b"}));
  // b last seen at 0, a at 50; now 200. Touching b moves it behind a.
  clock.Advance(milliseconds(101));  // 301: b silent > 300
  EXPECT_EQ(reg.Expired(), std::vector<std::string>{"b"});
  reg.Touch("b");
  EXPECT_TRUE(reg.Expired().empty());
  clock.Advance(milliseconds(50));  // 351: a silent 301
  EXPECT_EQ(reg.Expired(), std::vector<std::string>{"a"});
  reg.Touch("nobody");  // unknown: nothing
  reg.Remove("a");
  EXPECT_TRUE(reg.Expired().empty());
}

class SchedulerDeadlineTest : public ::testing::Test {
 protected:
  void SetUp() override {
    scratch_ = lodge::testing::ScratchDir();
    auto store = JobStore::Open(":memory:");
    ASSERT_TRUE(store.ok());
    store_ = *std::move(store);
    SchedulerOptions opt;
    opt.segment_deadline = milliseconds(1000);
    opt.output_dir = scratch_ + "/out";
    scheduler_ = std::make_unique<Scheduler>(store_.get(), &backend_, &clock_, opt);
  }
  std::string SubmitPlanned(int windows) {
    auto spec = lodge::testing::FakeSpec("song", windows * 256, 7);
    auto id = scheduler_->Submit(spec);
    EXPECT_TRUE(id.ok());
    scheduler_->OnPlanned(*id, backend_.Plan(spec));
    return *id;
  }
  v1::SegmentResult Compute(const v1::SegmentTask& task) {
    return lodge::testing::ComputeResult(executor_, task);
  }

  std::string scratch_;
  FakeClock clock_;
  lodge::testing::FakeBackend backend_{kHash};
  lodge::testing::FakeExecutor executor_{kHash};
  WorkerRegistry registry_{&clock_, milliseconds(100), 3};
  std::unique_ptr<JobStore> store_;
  std::unique_ptr<Scheduler> scheduler_;
};

TEST_F(SchedulerDeadlineTest, DeadlinesFollowDispatchesResultsAndExpiry) {
  SubmitPlanned(3);
  EXPECT_EQ(scheduler_->NextDeadline(), transport::Clock::TimePoint::max());
  const auto t0 = clock_.Now();
  registry_.Add(Entry("a", 1));
  auto first = scheduler_->AssignWork(registry_);
  ASSERT_EQ(first.size(), 1u);
  EXPECT_EQ(scheduler_->NextDeadline(), t0 + milliseconds(1000));
  clock_.Advance(milliseconds(300));
  registry_.Add(Entry("b", 1));
  auto second = scheduler_->AssignWork(registry_);
  ASSERT_EQ(second.size(), 1u);
  EXPECT_EQ(second[0].worker_identity, "b");
  EXPECT_EQ(scheduler_->NextDeadline(), t0 + milliseconds(1000));
  // a's result removes its deadline: b's is next.
  ASSERT_TRUE(scheduler_->OnResult("a", registry_, Compute(first[0].task)).ok());
  EXPECT_EQ(scheduler_->NextDeadline(), t0 + milliseconds(1300));
  auto third = scheduler_->AssignWork(registry_);  // window 2 to a, at t0 + 300
  ASSERT_EQ(third.size(), 1u);
  clock_.Advance(milliseconds(999));  // t0 + 1299: nothing expires
  scheduler_->ExpireDeadlines();
  EXPECT_TRUE(scheduler_->TakeCancels().empty());
  clock_.Advance(milliseconds(1));  // t0 + 1300: both windows out since t0 + 300 expire
  scheduler_->ExpireDeadlines();
  auto cancels = scheduler_->TakeCancels();
  ASSERT_EQ(cancels.size(), 2u);
  EXPECT_EQ(scheduler_->NextDeadline(), transport::Clock::TimePoint::max());
  // Requeued (one failure each of max 3): dispatched again when the workers answer.
  for (auto& [worker, ref] : cancels) {
    WorkerEntry* w = registry_.Find(worker);
    ASSERT_NE(w, nullptr);
    registry_.TakeOutstanding(*w, AttemptKey(ref.job_id(), ref.window_index(), ref.attempt()));
  }
  auto again = scheduler_->AssignWork(registry_);
  EXPECT_EQ(again.size(), 2u);
  EXPECT_EQ(scheduler_->NextDeadline(), clock_.Now() + milliseconds(1000));
}

TEST(JobStoreBatchTest, OneBatchHoldsManyWritesAndAFailedOneDoesNotSpoilIt) {
  const std::string path = lodge::testing::ScratchDir() + "/batch.db";
  {
    auto s = JobStore::Open(path);
    ASSERT_TRUE(s.ok());
    JobStore& store = **s;
    JobRow j;
    j.id = "j1";
    j.song = "x";
    j.spec = "spec";
    ASSERT_TRUE(store.CreateJob(j).ok());
    ASSERT_TRUE(store.SavePlan("j1", "plan", {"t0", "t1", "t2"}).ok());
    {
      JobStore::Batch batch(&store);
      ASSERT_TRUE(store.StartAttempt("j1", 0, 1, "w", 1).ok());
      // The same attempt twice violates the primary key: that write fails alone.
      EXPECT_FALSE(store.StartAttempt("j1", 0, 1, "w", 1).ok());
      ASSERT_TRUE(store.SaveResult("j1", 0, 1, "m0", 0.5, 2).ok());
      ASSERT_TRUE(store.StartAttempt("j1", 1, 1, "w", 3).ok());
      ASSERT_TRUE(store.SaveResult("j1", 1, 1, "m1", 0.5, 4).ok());
      // Reads inside the batch see its writes (FinishJob loads the results in the same tick).
      auto inside = store.LoadResults("j1");
      ASSERT_TRUE(inside.ok());
      EXPECT_EQ(*inside, (std::vector<std::string>{"m0", "m1"}));
      {
        JobStore::Batch nested(&store);  // joins the outer batch
        ASSERT_TRUE(store.StartAttempt("j1", 2, 1, "w", 5).ok());
        EXPECT_TRUE(nested.Commit().ok());
      }
      EXPECT_TRUE(batch.Commit().ok());
    }
    {
      JobStore::Batch uncommitted(&store);  // committed by its destructor
      ASSERT_TRUE(store.SaveResult("j1", 2, 1, "m2", 0.5, 6).ok());
    }
  }
  auto s = JobStore::Open(path);  // as after a restart
  ASSERT_TRUE(s.ok());
  auto wins = (*s)->LoadWindows("j1");
  ASSERT_TRUE(wins.ok());
  ASSERT_EQ(wins->size(), 3u);
  for (const WindowRow& w : *wins) {
    EXPECT_TRUE(w.done) << "window " << w.idx;
    EXPECT_EQ(w.attempts, 1) << "window " << w.idx;
  }
  EXPECT_EQ(*(*s)->LoadResults("j1"), (std::vector<std::string>{"m0", "m1", "m2"}));
  auto attempts = (*s)->LoadAttempts("j1");
  ASSERT_TRUE(attempts.ok());
  ASSERT_EQ(attempts->size(), 3u);
  for (const AttemptRow& a : *attempts) EXPECT_EQ(a.outcome, "ok") << "window " << a.idx;
}

}  // namespace
}  // namespace lodge::coordinator
