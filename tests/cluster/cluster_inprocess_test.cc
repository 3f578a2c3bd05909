// The cluster in one process (coordinator + K workers, one zmq context, tcp://127.0.0.1:*),
// fake pipeline: byte-identical output with 1, 2 and 3 workers; hand-back on worker shutdown;
// cancel; rejection of malformed frames, unknown message types and versions, oversize
// messages, a worker with the wrong model hash and a client without the right CURVE key, each
// logged with its reason while the coordinator keeps serving.
#include <gtest/gtest.h>

#include <condition_variable>
#include <future>
#include <map>
#include <mutex>
#include <set>
#include <zmq_addon.hpp>

#include "common/base/file_util.h"
#include "common/transport/envelope.h"
#include "common/transport/protocol.h"
#include "coordinator/job_store.h"
#include "lodge/v1/worker.pb.h"
#include "tests/cluster/cluster_harness.h"
#include "tests/cluster/log_capture.h"
#include "tests/util/test_util.h"

namespace lodge::testing {
namespace {

constexpr int kSongFrames = 6 * 256 + 17;  // 6 windows and a remainder

// Signals from compute threads to the test thread. Declare it before the InProcessCluster:
// worker threads may call Push until the cluster's destructor has joined them (TSan found a
// Push into a destroyed Events when it was declared after the cluster).
class Events {
 public:
  void Push(const v1::SegmentTask& t) {
    std::lock_guard<std::mutex> l(mu_);
    started_.push_back(t.window_index());
    cv_.notify_all();
  }
  bool WaitStarted(int window, int timeout_ms = 10000) {
    std::unique_lock<std::mutex> l(mu_);
    return cv_.wait_for(l, std::chrono::milliseconds(timeout_ms), [&] {
      return std::find(started_.begin(), started_.end(), window) != started_.end();
    });
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<int> started_;
};

std::string Submit(transport::CoordinatorClient& c, const v1::JobSpec& spec) {
  v1::ClientRequest req;
  *req.mutable_submit()->mutable_spec() = spec;
  auto reply = c.Call(req);
  EXPECT_TRUE(reply.ok()) << reply.status().ToString();
  return reply.ok() ? reply->submit().job_id() : "";
}

std::vector<uint8_t> Fetch(transport::CoordinatorClient& c, const std::string& job) {
  v1::ClientRequest req;
  req.mutable_fetch()->set_job_id(job);
  auto reply = c.Call(req);
  EXPECT_TRUE(reply.ok()) << reply.status().ToString();
  if (!reply.ok()) return {};
  const std::string& b = reply->fetch().motion_npy();
  return {b.begin(), b.end()};
}

Status ListOk(transport::CoordinatorClient& c) {
  v1::ClientRequest req;
  req.mutable_list();
  return c.Call(req).status();
}

class ClusterWorkersTest : public ::testing::TestWithParam<int> {};

TEST_P(ClusterWorkersTest, OutputIsByteIdenticalToTheSingleProcessRun) {
  const int k = GetParam();
  InProcessCluster cluster;
  ASSERT_TRUE(cluster.StartCoordinator().ok());
  for (int i = 0; i < k; ++i) cluster.AddWorker(kFakeHash, /*capacity=*/2);
  ASSERT_TRUE(cluster.StartWorkers().ok());
  auto client = cluster.Client();
  const v1::JobSpec spec = FakeSpec("song one", kSongFrames, 1234);
  const std::string job = Submit(*client, spec);
  auto info = cluster.WaitTerminal(*client, job);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
  EXPECT_EQ(info->windows_done(), 6);
  EXPECT_EQ(info->windows_total(), 6);
  auto ref = FakeReference(spec, kFakeHash);
  ASSERT_TRUE(ref.ok());
  auto file = ReadFileBytes(info->output_path());
  ASSERT_TRUE(file.ok()) << file.status().ToString();
  EXPECT_EQ(*file, *ref);
  EXPECT_EQ(Fetch(*client, job), *ref);
  EXPECT_NE(info->output_path().find("song_one.npy"), std::string::npos);
}

INSTANTIATE_TEST_SUITE_P(OneTwoThree, ClusterWorkersTest, ::testing::Values(1, 2, 3));

// Numerics fingerprints (coordinator/numerics_pin.h): each worker's READY numerics are shown
// by `workers`; a job's windows come from one fingerprint unless the coordinator allows mixing;
// the job records the fingerprints it used and the coordinator's own.
class ClusterNumericsTest : public ::testing::TestWithParam<bool> {};

TEST_P(ClusterNumericsTest, WorkersShowTheirNumericsAndJobsRecordThem) {
  const bool allow_mixed = GetParam();
  InProcessCluster cluster;
  coordinator::CoordinatorOptions tweak;
  tweak.scheduler.allow_mixed_numerics = allow_mixed;
  ASSERT_TRUE(cluster.StartCoordinator(&tweak).ok());
  const std::string kNew = "isa=avx2+fma;precision=fp32;libs=test";
  cluster.AddWorker(kFakeHash, /*capacity=*/1)->numerics_value = kNew;
  cluster.AddWorker(kFakeHash, /*capacity=*/1)->numerics_value = "";  // an older worker
  ASSERT_TRUE(cluster.StartWorkers().ok());
  auto client = cluster.Client();
  // Both READYs in (bounded: each call is one round trip; the harness never sleeps).
  v1::ClientRequest req;
  req.mutable_workers();
  StatusOr<v1::ClientReply> listed = client->Call(req);
  for (int i = 0; i < 2000 && listed.ok() && listed->workers().workers_size() < 2; ++i) {
    listed = client->Call(req);
  }
  ASSERT_TRUE(listed.ok()) << listed.status().ToString();
  ASSERT_EQ(listed->workers().workers_size(), 2);
  std::multiset<std::string> shown;
  for (const auto& w : listed->workers().workers()) shown.insert(w.numerics());
  EXPECT_EQ(shown, (std::multiset<std::string>{"", kNew}));

  const v1::JobSpec spec = FakeSpec("song", kSongFrames, 99);
  const std::string job = Submit(*client, spec);
  auto info = cluster.WaitTerminal(*client, job);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
  // Both workers were free when the plan came in: with the flag they both took windows; without
  // it the second one's fingerprint differs from the first dispatch's, so it took none.
  const std::set<std::string> used(info->window_numerics().begin(), info->window_numerics().end());
  if (allow_mixed) {
    EXPECT_EQ(used, (std::set<std::string>{"", kNew}));
  } else {
    EXPECT_EQ(used.size(), 1u);
  }
  EXPECT_EQ(info->global_numerics(), cluster.backend().numerics());
  auto ref = FakeReference(spec, kFakeHash);
  ASSERT_TRUE(ref.ok());
  EXPECT_EQ(Fetch(*client, job), *ref);
}

INSTANTIATE_TEST_SUITE_P(MixedOrNot, ClusterNumericsTest, ::testing::Bool());

// JobInfo's server fields (issue 15): a QUEUED job shows its global stage's progress (not
// 0/0) and when the stage started; a finished job keeps its start, so its run time
// (finished - started) is known apart from its age (since created).
TEST(ClusterTest, QueuedJobShowsItsGlobalStageProgressAndItsStart) {
  InProcessCluster cluster;
  std::promise<void> planning, release;
  std::shared_future<void> released = release.get_future().share();
  cluster.backend().on_plan = [&planning, released](const v1::JobSpec&) {
    planning.set_value();
    released.wait_for(std::chrono::seconds(30));  // bounded: a failing test still ends
  };
  ASSERT_TRUE(cluster.StartCoordinator().ok());
  cluster.AddWorker();
  ASSERT_TRUE(cluster.StartWorkers().ok());
  auto client = cluster.Client();
  const std::string job = Submit(*client, FakeSpec("s", 2 * 256, 4));
  planning.get_future().wait();
  v1::ClientRequest status;
  status.mutable_status()->set_job_id(job);
  auto queued = client->Call(status);
  ASSERT_TRUE(queued.ok()) << queued.status().ToString();
  const v1::JobInfo& q = queued->status().job();
  EXPECT_EQ(q.state(), v1::JOB_QUEUED);
  EXPECT_EQ(q.global_steps_total(), FakeBackend::kFakePlanSteps);
  EXPECT_EQ(q.global_steps_done(), FakeBackend::kFakePlanSteps / 2);
  EXPECT_GE(q.started_unix(), q.created_unix());
  EXPECT_GT(q.started_unix(), 0);
  v1::ClientRequest list;
  list.mutable_list();
  auto listed = client->Call(list);
  ASSERT_TRUE(listed.ok() && listed->list().jobs_size() == 1);
  EXPECT_EQ(listed->list().jobs(0).global_steps_total(), FakeBackend::kFakePlanSteps);
  release.set_value();
  auto done = cluster.WaitTerminal(*client, job);
  ASSERT_TRUE(done.ok()) << done.status().ToString();
  EXPECT_EQ(done->state(), v1::JOB_SUCCEEDED) << done->error().message();
  EXPECT_EQ(done->started_unix(), q.started_unix());
  EXPECT_EQ(done->global_steps_total(), 0) << "only a QUEUED job reports global progress";
  // Workers: a tcp:// peer's address as the coordinator sees it.
  v1::ClientRequest workers;
  workers.mutable_workers();
  auto w = client->Call(workers);
  ASSERT_TRUE(w.ok() && w->workers().workers_size() == 1);
  EXPECT_EQ(w->workers().workers(0).address(), "127.0.0.1");
}

// `lodge list` over more jobs than one reply may carry: before paging, the whole list passed
// the message limit and the coordinator answered "reply too large" (fuzz.coordinator found it;
// a studio's coordinator reaches it after months of jobs). Pages are bounded by the limit and by
// page_size, and walking them yields every job once, oldest first.
TEST(ClusterTest, ListPagesThroughMoreJobsThanOneReplyHolds) {
  InProcessCluster cluster;
  coordinator::CoordinatorOptions tweak;
  tweak.max_message_bytes = 64 << 10;
  ASSERT_TRUE(cluster.StartCoordinator(&tweak).ok());
  auto client = cluster.Client();
  constexpr int kJobs = 150;
  std::vector<std::string> submitted;
  for (int i = 0; i < kJobs; ++i) {
    // ~1 KiB of song name per job: 150 jobs are ~150 KiB of JobInfo, 64 KiB allowed.
    const std::string song = "song " + std::to_string(i) + " " + std::string(1000, 'x');
    submitted.push_back(Submit(*client, FakeSpec(song, 300, 1000 + i)));
    ASSERT_FALSE(submitted.back().empty());
  }
  v1::ClientRequest req;
  req.mutable_list();
  std::vector<std::string> listed;
  int pages = 0;
  double last_created = 0;
  do {
    auto reply = client->Call(req);
    ASSERT_TRUE(reply.ok()) << reply.status().ToString();
    ASSERT_TRUE(reply->has_list());
    EXPECT_LE(reply->ByteSizeLong(), tweak.max_message_bytes);
    EXPECT_GT(reply->list().jobs_size(), 0);
    for (const v1::JobInfo& j : reply->list().jobs()) {
      EXPECT_GE(j.created_unix(), last_created);
      last_created = j.created_unix();
      listed.push_back(j.job_id());
    }
    ++pages;
    ASSERT_LT(pages, kJobs) << "the pages do not end";
    req.mutable_list()->set_page_token(reply->list().next_page_token());
  } while (!req.list().page_token().empty());
  EXPECT_GE(pages, 3);
  std::vector<std::string> sorted_listed = listed, sorted_submitted = submitted;
  std::sort(sorted_listed.begin(), sorted_listed.end());
  std::sort(sorted_submitted.begin(), sorted_submitted.end());
  EXPECT_EQ(sorted_listed, sorted_submitted) << "every job exactly once";

  v1::ClientRequest small;
  small.mutable_list()->set_page_size(7);
  auto seven = client->Call(small);
  ASSERT_TRUE(seven.ok()) << seven.status().ToString();
  EXPECT_EQ(seven->list().jobs_size(), 7);
  EXPECT_EQ(seven->list().jobs(0).job_id(), listed[0]);
  EXPECT_FALSE(seven->list().next_page_token().empty());

  const std::vector<std::string> bad_tokens = {"garbage", "nan:j1", "12:", "1x:j1",
                                               std::string(300, '1') + ":j1"};
  for (const std::string& bad : bad_tokens) {
    v1::ClientRequest r;
    r.mutable_list()->set_page_token(bad);
    auto refused = client->Call(r);
    ASSERT_FALSE(refused.ok()) << bad;
    EXPECT_EQ(refused.status().code(), StatusCode::kInvalidArgument) << refused.status().ToString();
    EXPECT_NE(refused.status().message().find("page_token"), std::string::npos)
        << refused.status().ToString();
  }
}

// A job whose error quotes bytes that are not UTF-8 (here a corrupt .npy header key, as
// fuzz.coordinator found): a proto3 string must be UTF-8, so before the fix every status and
// list reply that carried this job failed to parse in the client, and one bad song broke
// `lodge list` for all. The message now carries U+FFFD in place of the bytes.
TEST(ClusterTest, AJobErrorQuotingInvalidUtf8StillReachesClients) {
  InProcessCluster cluster;
  ASSERT_TRUE(cluster.StartCoordinator().ok());
  auto client = cluster.Client();
  v1::JobSpec spec = FakeSpec("latin-1 header", 300, 7);
  std::string npy = spec.features_npy();
  const size_t key = npy.find("fortran_order");
  ASSERT_NE(key, std::string::npos);
  npy[key + 7] = '\xA1';
  spec.set_features_npy(npy);
  const std::string job = Submit(*client, spec);
  ASSERT_FALSE(job.empty());
  auto info = cluster.WaitTerminal(*client, job);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  ASSERT_EQ(info->state(), v1::JOB_FAILED);
  EXPECT_NE(info->error().message().find("fortran\xEF\xBF\xBDorder"), std::string::npos)
      << info->error().message();
  v1::ClientRequest list;
  list.mutable_list();
  auto listed = client->Call(list);
  ASSERT_TRUE(listed.ok()) << listed.status().ToString();
  ASSERT_EQ(listed->list().jobs_size(), 1);
  EXPECT_EQ(listed->list().jobs(0).error().message(), info->error().message());
}

TEST(ClusterTest, WorkerShutdownHandsBackItsSegmentWhichAnotherWorkerFinishes) {
  Events events;  // before the cluster: its workers call Push until it is destroyed
  InProcessCluster cluster;
  ASSERT_TRUE(cluster.StartCoordinator().ok());
  FakeExecutor* a = cluster.AddWorker();
  a->block_window = 2;
  a->on_start = [&](const v1::SegmentTask& t) { events.Push(t); };
  ASSERT_TRUE(cluster.StartWorkers().ok());
  auto client = cluster.Client();
  const v1::JobSpec spec = FakeSpec("s", kSongFrames, 5);
  const std::string job = Submit(*client, spec);
  ASSERT_TRUE(events.WaitStarted(2));
  cluster.AddWorker();
  ASSERT_TRUE(cluster.StartWorkers().ok());
  cluster.StopWorker(0);  // SIGTERM path: DISCONNECT with the segment handed back
  auto info = cluster.WaitTerminal(*client, job);
  ASSERT_TRUE(info.ok());
  ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED);
  EXPECT_EQ(*ReadFileBytes(info->output_path()), *FakeReference(spec, kFakeHash));
  auto store = coordinator::JobStore::Open(cluster.options().store_path);
  ASSERT_TRUE(store.ok());
  auto attempts = (*store)->LoadAttempts(job);
  ASSERT_TRUE(attempts.ok());
  int handed_back = 0;
  for (const auto& at : *attempts) handed_back += at.idx == 2 && at.outcome == "handed_back";
  EXPECT_EQ(handed_back, 1);
}

TEST(ClusterTest, CoordinatorKeepsServingWhileAJobsOutputsAreWritten) {
  // Declared before the cluster so they outlive its background threads.
  std::promise<void> entered, release;
  std::shared_future<void> released = release.get_future().share();
  InProcessCluster cluster;
  cluster.backend().on_write_outputs = [&] {
    entered.set_value();
    released.wait();
  };
  // Released on every way out of the test, so a failing assertion cannot leave the pool blocked.
  struct Releaser {
    std::promise<void>& p;
    bool fired = false;
    void Fire() {
      if (!fired) p.set_value();
      fired = true;
    }
    ~Releaser() { Fire(); }
  } releaser{release};
  ASSERT_TRUE(cluster.StartCoordinator().ok());
  cluster.AddWorker();
  ASSERT_TRUE(cluster.StartWorkers().ok());
  auto client = cluster.Client();
  const std::string job = Submit(*client, FakeSpec("s", 2 * 256, 9));
  ASSERT_EQ(entered.get_future().wait_for(std::chrono::seconds(20)), std::future_status::ready);
  // The outputs are being written (blocked): the server thread still answers, the job is
  // running with every window done, and the worker is still registered.
  v1::ClientRequest req;
  req.mutable_status()->set_job_id(job);
  auto reply = client->Call(req);
  ASSERT_TRUE(reply.ok()) << reply.status().ToString();
  EXPECT_EQ(reply->status().job().state(), v1::JOB_RUNNING);
  EXPECT_EQ(reply->status().job().windows_done(), 2);
  v1::ClientRequest workers;
  workers.mutable_workers();
  auto listed = client->Call(workers);
  ASSERT_TRUE(listed.ok()) << listed.status().ToString();
  EXPECT_EQ(listed->workers().workers_size(), 1);
  releaser.Fire();
  auto info = cluster.WaitTerminal(*client, job);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
}

TEST(ClusterTest, FetchOverTheMessageLimitIsAnsweredWithTheReason) {
  InProcessCluster cluster;
  coordinator::CoordinatorOptions tweak;
  tweak.max_message_bytes = 200 << 10;  // a window's result fits, the 2-window song does not
  ASSERT_TRUE(cluster.StartCoordinator(&tweak).ok());
  cluster.AddWorker();
  ASSERT_TRUE(cluster.StartWorkers().ok());
  auto client = cluster.Client();
  const std::string job = Submit(*client, FakeSpec("s", 2 * 256, 3));
  auto info = cluster.WaitTerminal(*client, job);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
  v1::ClientRequest req;
  req.mutable_fetch()->set_job_id(job);
  auto reply = client->Call(req);
  ASSERT_FALSE(reply.ok());
  EXPECT_EQ(reply.status().code(), StatusCode::kResourceExhausted) << reply.status().ToString();
  EXPECT_NE(reply.status().message().find("--max-message-mb"), std::string::npos)
      << reply.status().ToString();
  EXPECT_TRUE(ListOk(*client).ok());  // the coordinator keeps serving
}

TEST(ClusterTest, WorkerReconnectsToARestartedCoordinatorWhichResumesTheJob) {
  Events events;  // before the cluster: its workers call Push until it is destroyed
  InProcessCluster cluster;
  ASSERT_TRUE(cluster.StartCoordinator().ok());
  FakeExecutor* a = cluster.AddWorker();
  a->block_window = 2;
  a->block_first_attempt_only = true;
  a->on_start = [&](const v1::SegmentTask& t) { events.Push(t); };
  ASSERT_TRUE(cluster.StartWorkers().ok());
  const v1::JobSpec spec = FakeSpec("s", kSongFrames, 8);
  std::string job;
  {
    auto client = cluster.Client();
    job = Submit(*client, spec);
  }
  ASSERT_TRUE(events.WaitStarted(2));
  // Clean coordinator shutdown: the worker is told, backs off and reconnects (READY) to the new
  // coordinator on the same endpoint, which resumes the job from the store.
  ASSERT_TRUE(cluster.RestartCoordinator().ok());
  auto client = cluster.Client();
  auto info = cluster.WaitTerminal(*client, job);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
  EXPECT_EQ(*ReadFileBytes(info->output_path()), *FakeReference(spec, kFakeHash));
  auto store = coordinator::JobStore::Open(cluster.options().store_path);
  auto attempts = (*store)->LoadAttempts(job);
  ASSERT_TRUE(attempts.ok());
  std::map<int, int> per_window;
  for (const auto& at : *attempts) ++per_window[at.idx];
  EXPECT_EQ(per_window[0], 1);
  EXPECT_EQ(per_window[1], 1);
  EXPECT_EQ(per_window[2], 2);  // restart-lost + the retry on the reconnected worker
}

TEST(ClusterTest, CancelEndsARunningJob) {
  Events events;  // before the cluster: its workers call Push until it is destroyed
  InProcessCluster cluster;
  ASSERT_TRUE(cluster.StartCoordinator().ok());
  FakeExecutor* a = cluster.AddWorker();
  a->block_window = 1;
  a->on_start = [&](const v1::SegmentTask& t) { events.Push(t); };
  ASSERT_TRUE(cluster.StartWorkers().ok());
  auto client = cluster.Client();
  const std::string job = Submit(*client, FakeSpec("s", kSongFrames, 5));
  ASSERT_TRUE(events.WaitStarted(1));
  v1::ClientRequest req;
  req.mutable_cancel()->set_job_id(job);
  auto reply = client->Call(req);
  ASSERT_TRUE(reply.ok());
  EXPECT_EQ(reply->cancel().job().state(), v1::JOB_CANCELLED);
  auto info = cluster.WaitTerminal(*client, job);
  EXPECT_EQ(info->state(), v1::JOB_CANCELLED);
  // The worker got the cancel, so its slot is free: a second job completes.
  a->block_window = -1;
  const std::string job2 = Submit(*client, FakeSpec("t", 512, 6));
  EXPECT_EQ(cluster.WaitTerminal(*client, job2)->state(), v1::JOB_SUCCEEDED);
}

TEST(ClusterTest, HeartbeatsFlowWhileASegmentComputesSoTheWorkerIsNotEvicted) {
  // Silent for liveness x heartbeat = 1 s means evicted; the watch below lasts 2.5 s.
  Events events;  // before the cluster: its workers call Push until it is destroyed
  InProcessCluster cluster;
  ASSERT_TRUE(cluster.StartCoordinator().ok());
  FakeExecutor* a = cluster.AddWorker();
  a->block_window = 0;
  a->on_start = [&](const v1::SegmentTask& t) { events.Push(t); };
  ASSERT_TRUE(cluster.StartWorkers().ok());
  auto client = cluster.Client();
  const std::string job = Submit(*client, FakeSpec("s", 512, 5));
  ASSERT_TRUE(events.WaitStarted(0));
  // A watch that cannot fire (nothing changes while window 0 blocks) returns after 2500 ms,
  // ten heartbeat intervals (2.5 eviction windows), with the job still running.
  v1::ClientRequest watch;
  watch.mutable_status()->set_job_id(job);
  watch.mutable_status()->set_wait_ms(2500);
  watch.mutable_status()->set_known_state(v1::JOB_RUNNING);
  watch.mutable_status()->set_known_windows_done(0);
  auto reply = client->Call(watch);
  ASSERT_TRUE(reply.ok());
  EXPECT_EQ(reply->status().job().state(), v1::JOB_RUNNING);
  v1::ClientRequest req;
  req.mutable_workers();
  auto workers = client->Call(req);
  ASSERT_TRUE(workers.ok());
  ASSERT_EQ(workers->workers().workers_size(), 1);
  EXPECT_EQ(workers->workers().workers(0).busy(), 1);
  EXPECT_LT(workers->workers().workers(0).last_seen_seconds_ago(), 1.0);  // < liveness window
  auto store = coordinator::JobStore::Open(cluster.options().store_path);
  ASSERT_TRUE(store.ok());
  auto attempts = (*store)->LoadAttempts(job);
  ASSERT_TRUE(attempts.ok());
  ASSERT_EQ(attempts->size(), 1u);  // never evicted, never retried
  EXPECT_EQ((*attempts)[0].outcome, "running");
}

TEST(ClusterTest, RetryCapFailsTheJobWithTheReason) {
  InProcessCluster cluster;
  ASSERT_TRUE(cluster.StartCoordinator().ok());
  cluster.AddWorker()->fail_window = 1;
  ASSERT_TRUE(cluster.StartWorkers().ok());
  auto client = cluster.Client();
  const std::string job = Submit(*client, FakeSpec("s", 3 * 256, 5));
  auto info = cluster.WaitTerminal(*client, job);
  ASSERT_TRUE(info.ok());
  EXPECT_EQ(info->state(), v1::JOB_FAILED);
  EXPECT_EQ(info->error().code(), v1::UNAVAILABLE);
  EXPECT_NE(info->error().message().find("window 1 failed after 3 attempt(s)"), std::string::npos)
      << info->error().message();
  EXPECT_EQ(info->retries(), 2);
}

TEST(ClusterTest, WorkerWithAnotherModelHashIsRejectedWithALoggedReason) {
  LogCapture logs;
  {
    InProcessCluster cluster;
    ASSERT_TRUE(cluster.StartCoordinator().ok());
    cluster.AddWorker("fake:model-b");
    ASSERT_TRUE(cluster.StartWorkers().ok());
    auto client = cluster.Client();
    const v1::JobSpec spec = FakeSpec("s", 2 * 256, 9);
    const std::string job = Submit(*client, spec);
    cluster.AddWorker(kFakeHash);
    ASSERT_TRUE(cluster.StartWorkers().ok());
    auto info = cluster.WaitTerminal(*client, job);
    ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED);
    v1::ClientRequest req;
    req.mutable_workers();
    auto reply = client->Call(req);
    ASSERT_TRUE(reply.ok());
    for (const auto& w : reply->workers().workers()) EXPECT_EQ(w.model_hash(), kFakeHash);
    EXPECT_EQ(reply->workers().workers_size(), 1);
  }
  EXPECT_TRUE(logs.Contains("has model fake:model-b, the coordinator fake:model-a")) << logs.text();
}

// Raw DEALER for sending bad input.
class RawPeer {
 public:
  RawPeer(zmq::context_t& ctx, const std::string& endpoint) : s_(ctx, zmq::socket_type::dealer) {
    s_.set(zmq::sockopt::linger, 0);
    s_.connect(endpoint);
  }
  void Send(const std::vector<std::string>& frames) {
    std::vector<zmq::const_buffer> bufs;
    for (const auto& f : frames) bufs.push_back(zmq::buffer(f));
    zmq::send_multipart(s_, bufs);
  }
  // The Error of the next reply (ClientReply.error or CoordinatorToWorker.error).
  StatusOr<v1::Error> NextError(bool client) {
    zmq::pollitem_t item{s_.handle(), 0, ZMQ_POLLIN, 0};
    if (zmq::poll(&item, 1, std::chrono::milliseconds(5000)) == 0)
      return DeadlineExceededError("no reply");
    auto env = transport::ReceiveEnvelope(s_, false, 1 << 20);
    if (!env.ok()) return env.status();
    if (client) {
      v1::ClientReply r;
      r.ParseFromString(env->body);
      return r.error();
    }
    v1::CoordinatorToWorker m;
    m.ParseFromString(env->body);
    return m.error();
  }

 private:
  zmq::socket_t s_;
};

TEST(ClusterTest, BadMessagesAreRejectedWithALoggedReasonAndServiceContinues) {
  LogCapture logs;
  {
    InProcessCluster cluster;
    coordinator::CoordinatorOptions opt;
    opt.max_message_bytes = 256 << 10;
    ASSERT_TRUE(cluster.StartCoordinator(&opt).ok());
    auto client = cluster.Client();
    ASSERT_TRUE(ListOk(*client).ok());
    const std::string header(transport::kProtocolHeader);
    RawPeer raw(cluster.context(), cluster.coordinator().client_endpoint());

    raw.Send({header, "a", "b"});  // malformed: three frames
    auto e = raw.NextError(true);
    ASSERT_TRUE(e.ok());
    EXPECT_EQ(e->code(), v1::INVALID_ARGUMENT);
    EXPECT_NE(e->message().find("3 frames"), std::string::npos);

    raw.Send({"LODGE02", "x"});  // unknown protocol version
    e = raw.NextError(true);
    EXPECT_EQ(e->code(), v1::UNIMPLEMENTED);

    raw.Send({header, std::string("\x0a\xff\xff\xff", 4)});  // body that does not parse
    e = raw.NextError(true);
    EXPECT_EQ(e->code(), v1::INVALID_ARGUMENT);

    v1::ClientRequest unknown;  // a request type this coordinator does not know (field 99)
    unknown.set_request_id(7);
    std::string body;
    unknown.SerializeToString(&body);
    body += std::string("\x9a\x06\x00", 3);  // field 99, length-delimited, empty
    raw.Send({header, body});
    e = raw.NextError(true);
    EXPECT_EQ(e->code(), v1::UNIMPLEMENTED);
    EXPECT_NE(e->message().find("unknown client request type"), std::string::npos);

    raw.Send({header, std::string(400 << 10, 'x')});  // over the 256 KiB limit
    e = raw.NextError(true);
    EXPECT_EQ(e->code(), v1::RESOURCE_EXHAUSTED);

    // The worker socket too: garbage, then an unknown message type.
    RawPeer wraw(cluster.context(), cluster.coordinator().worker_endpoint());
    wraw.Send({"garbage"});
    EXPECT_EQ(wraw.NextError(false)->code(), v1::INVALID_ARGUMENT);
    v1::WorkerToCoordinator w;
    w.SerializeToString(&body);
    wraw.Send({header, body});
    EXPECT_EQ(wraw.NextError(false)->code(), v1::UNIMPLEMENTED);

    // Still serving: a real job completes.
    cluster.AddWorker();
    ASSERT_TRUE(cluster.StartWorkers().ok());
    const std::string job = Submit(*client, FakeSpec("s", 512, 3));
    EXPECT_EQ(cluster.WaitTerminal(*client, job)->state(), v1::JOB_SUCCEEDED);
  }
  const std::string text = [&] { return logs.text(); }();
  EXPECT_NE(text.find("3 frames, expected 2"), std::string::npos) << text;
  EXPECT_NE(text.find("unsupported protocol version 'LODGE02'"), std::string::npos);
  EXPECT_NE(text.find("protobuf parse failed"), std::string::npos);
  EXPECT_NE(text.find("unknown client request type"), std::string::npos);
  EXPECT_NE(text.find("over the limit of 262144"), std::string::npos);
  EXPECT_NE(text.find("unknown worker message type"), std::string::npos);
}

TEST(ClusterTest, CurveLetsInOnlyListedKeys) {
  LogCapture logs;
  auto server = transport::GenerateCurveKeyPair();
  auto good_client = transport::GenerateCurveKeyPair();
  auto bad_client = transport::GenerateCurveKeyPair();
  auto good_worker = transport::GenerateCurveKeyPair();
  ASSERT_TRUE(server.ok() && good_client.ok() && bad_client.ok() && good_worker.ok());
  {
    InProcessCluster cluster;
    coordinator::CoordinatorOptions opt;
    opt.curve_keys = *server;
    opt.allowed_clients = {good_client->public_key};
    opt.allowed_workers = {good_worker->public_key};
    ASSERT_TRUE(cluster.StartCoordinator(&opt).ok());
    auto good = cluster.Client(server->public_key, &*good_client);
    ASSERT_TRUE(ListOk(*good).ok());
    auto bad = cluster.Client(server->public_key, &*bad_client, /*timeout_ms=*/500);
    EXPECT_EQ(ListOk(*bad).code(), StatusCode::kUnavailable);
    auto plain = cluster.Client("", nullptr, /*timeout_ms=*/500);  // no CURVE at all
    EXPECT_EQ(ListOk(*plain).code(), StatusCode::kUnavailable);
    EXPECT_TRUE(ListOk(*good).ok());  // still serving
    cluster.AddWorker(kFakeHash, 1, &*good_worker, server->public_key);
    ASSERT_TRUE(cluster.StartWorkers().ok());
    const std::string job = Submit(*good, FakeSpec("s", 512, 3));
    EXPECT_EQ(cluster.WaitTerminal(*good, job)->state(), v1::JOB_SUCCEEDED);
  }
  EXPECT_TRUE(logs.Contains("rejected CURVE key " + bad_client->public_key)) << logs.text();
}

TEST(ClusterTest, StatusOfAnUnknownJobIsNotFound) {
  InProcessCluster cluster;
  ASSERT_TRUE(cluster.StartCoordinator().ok());
  auto client = cluster.Client();
  v1::ClientRequest req;
  req.mutable_status()->set_job_id("nope");
  EXPECT_EQ(client->Call(req).status().code(), StatusCode::kNotFound);
  req.mutable_fetch()->set_job_id("nope");
  EXPECT_EQ(client->Call(req).status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace lodge::testing
