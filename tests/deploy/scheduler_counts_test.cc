// Scheduler::Counts and MetricsHook::MaybePublish over the real Scheduler (fake pipeline,
// FakeClock, in-memory store): what /metrics reports through a job's life.
#include <gtest/gtest.h>

#include <atomic>
#include <memory>
#include <string>

#include "coordinator/job_store.h"
#include "coordinator/metrics.h"
#include "coordinator/scheduler.h"
#include "coordinator/worker_registry.h"
#include "tests/cluster/fake_clock.h"
#include "tests/cluster/fake_pipeline.h"
#include "tests/util/test_util.h"

namespace lodge::coordinator {
namespace {

using std::chrono::milliseconds;
constexpr char kHash[] = "fake:model-a";
constexpr int kQueued = 0, kRunning = 1, kSucceeded = 2, kCancelled = 4;  // kJobStateLabels

bool Contains(const std::string& text, const std::string& line) {
  return text.find(line) != std::string::npos;
}

TEST(SchedulerCountsTest, FollowsAJobFromQueuedToDone) {
  testing::FakeClock clock;
  testing::FakeBackend backend{kHash};
  testing::FakeExecutor executor{kHash};
  auto store = JobStore::Open(":memory:");
  ASSERT_TRUE(store.ok()) << store.status().ToString();
  SchedulerOptions opt;
  opt.output_dir = lodge::testing::ScratchDir() + "/out";
  Scheduler scheduler(store->get(), &backend, &clock, opt);
  WorkerRegistry registry(&clock, milliseconds(100), 3);
  CoordinatorMetrics metrics(":memory:");
  MetricsHook hook(&metrics, &clock);

  const v1::JobSpec spec = testing::FakeSpec("song", 3 * 256, 7);
  auto job = scheduler.Submit(spec);
  ASSERT_TRUE(job.ok());
  EXPECT_EQ(scheduler.Counts().jobs[kQueued], 1);
  EXPECT_EQ(scheduler.Counts().windows_pending, 0);  // not planned yet
  scheduler.OnPlanned(*job, backend.Plan(spec));
  SchedulerCounts c = scheduler.Counts();
  EXPECT_EQ(c.jobs[kRunning], 1);
  EXPECT_EQ(c.windows_pending, 3);

  WorkerEntry w;
  w.identity = w.name = "w1";
  w.model_hash = kHash;
  w.capacity = 2;
  registry.Add(w);
  auto dispatched = scheduler.AssignWork(registry);
  ASSERT_EQ(dispatched.size(), 2u);
  for (const Dispatch& d : dispatched) hook.OnDispatch(d.task);
  c = scheduler.Counts();
  EXPECT_EQ(c.windows_pending, 1);
  EXPECT_EQ(c.windows_running, 2);

  std::atomic<bool> no{false};
  const v1::SegmentTask& task = dispatched[0].task;
  v1::SegmentResult r;
  r.set_job_id(task.job_id());
  r.set_window_index(task.window_index());
  r.set_attempt(task.attempt());
  auto motion = executor.Run(task, 1, no);
  ASSERT_TRUE(motion.ok());
  *r.mutable_motion() = *motion;
  clock.Advance(milliseconds(300));
  hook.OnResult(r);
  EXPECT_TRUE(scheduler.OnResult("w1", registry, r).ok());
  c = scheduler.Counts();
  EXPECT_EQ(c.windows_pending, 1);
  EXPECT_EQ(c.windows_running, 1);
  EXPECT_EQ(c.windows_done, 1);

  hook.MaybePublish(scheduler, registry, /*force=*/false);
  const std::string text = metrics.Render();
  EXPECT_TRUE(Contains(text, "lodge_segments_queued 1\n")) << text;
  EXPECT_TRUE(Contains(text, "lodge_segments_running 1\n"));
  EXPECT_TRUE(Contains(text, "lodge_segments_done 1\n"));
  EXPECT_TRUE(Contains(text, "lodge_jobs{state=\"running\"} 1\n"));
  EXPECT_TRUE(Contains(text, "lodge_worker_segments_done{worker=\"w1\"} 1\n"));
  EXPECT_TRUE(Contains(text, "lodge_worker_segments_running{worker=\"w1\"} 1\n"));
  EXPECT_TRUE(Contains(text, "lodge_segment_latency_seconds_sum 0.29999999999999999\n"));

  // Within kPublishInterval a second call publishes nothing new.
  ASSERT_TRUE(scheduler.Cancel(*job, registry).ok());
  hook.MaybePublish(scheduler, registry, /*force=*/false);
  EXPECT_TRUE(Contains(metrics.Render(), "lodge_jobs{state=\"running\"} 1\n"));
  clock.Advance(MetricsHook::kPublishInterval);
  hook.MaybePublish(scheduler, registry, /*force=*/false);
  const std::string after = metrics.Render();
  EXPECT_TRUE(Contains(after, "lodge_jobs{state=\"cancelled\"} 1\n")) << after;
  EXPECT_TRUE(Contains(after, "lodge_segments_queued 0\n"));
  EXPECT_EQ(scheduler.Counts().jobs[kSucceeded], 0);
  EXPECT_EQ(scheduler.Counts().jobs[kCancelled], 1);
}

}  // namespace
}  // namespace lodge::coordinator
