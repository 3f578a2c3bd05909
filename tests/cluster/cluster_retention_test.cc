// Retention and the durable numerics pin (label faults; issue 11 defect 6, issue 10), with the
// fake pipeline's product command lines (coordinator, workers) and the real `lodge` CLI:
//   - `lodge delete` / `lodge prune` remove an ended job's rows and outputs, refuse a running
//     job, and the store files shrink (incremental vacuum, a bounded step per loop turn);
//   - with --keep-finished the coordinator's memory does not grow with finished jobs
//     (VmRSS after 50 and after 200 short jobs);
//   - a coordinator restart between windows does not let another worker numerics into a job.
// No sleeps: waits are on stdout lines, process exits, status watches and request round trips.
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>

#include "common/transport/client.h"
#include "tests/cluster/fake_pipeline.h"
#include "tests/cluster/process_cluster.h"

namespace lodge::testing {
namespace {

constexpr int kExitMs = 10000;

// Rows of `table` for `job` (read while the coordinator runs: WAL readers do not block it).
int64_t CountRows(const std::string& store, const std::string& table, const std::string& job) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(store.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  const std::string column = table == "jobs" ? "id" : "job_id";
  const std::string sql = "SELECT count(*) FROM " + table + " WHERE " + column + "=?";
  sqlite3_stmt* st = nullptr;
  int64_t n = -1;
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr) == SQLITE_OK) {
    sqlite3_bind_text(st, 1, job.c_str(), -1, SQLITE_TRANSIENT);
    if (sqlite3_step(st) == SQLITE_ROW) n = sqlite3_column_int64(st, 0);
  }
  sqlite3_finalize(st);
  sqlite3_close(db);
  return n;
}

// The store's bytes on disk: the database and its WAL.
uintmax_t StoreBytes(const std::string& store) {
  uintmax_t total = 0;
  for (const char* suffix : {"", "-wal"}) {
    std::error_code ec;
    const auto n = std::filesystem::file_size(store + suffix, ec);
    if (!ec) total += n;
  }
  return total;
}

long RssKiB(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  }
  return -1;
}

class RetentionTest : public ProcessClusterTest {
 protected:
  StatusOr<v1::ClientReply> JobStatus(const Endpoints& ep, const std::string& job) {
    v1::ClientRequest req;
    req.mutable_status()->set_job_id(job);
    return Call(ep, req);
  }
  // Watches the job until `pred` holds for its info (or 20 s pass).
  v1::JobInfo WatchUntil(const Endpoints& ep, const std::string& job,
                         const std::function<bool(const v1::JobInfo&)>& pred) {
    zmq::context_t ctx;
    transport::ClientOptions opt;
    opt.endpoint = ep.clients;
    opt.timeout_ms = 3000;
    auto client = transport::CoordinatorClient::Connect(ctx, opt);
    EXPECT_TRUE(client.ok());
    v1::JobInfo info;
    info.set_windows_done(-1);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (client.ok() && std::chrono::steady_clock::now() < deadline) {
      v1::ClientRequest req;
      req.mutable_status()->set_job_id(job);
      req.mutable_status()->set_wait_ms(300);
      req.mutable_status()->set_known_state(info.state());
      req.mutable_status()->set_known_windows_done(info.windows_done());
      auto reply = (*client)->Call(req);
      if (!reply.ok()) continue;
      info = reply->status().job();
      if (pred(info)) break;
    }
    return info;
  }
  // Request round trips (each one a turn of the coordinator's loop, where the store is shrunk
  // a bounded step at a time) until the store is at most `bytes`, or 2000 turns.
  uintmax_t TurnsUntilStoreAtMost(const Endpoints& ep, uintmax_t bytes) {
    v1::ClientRequest list;
    list.mutable_list();
    for (int i = 0; i < 2000 && StoreBytes(store_) > bytes; ++i) (void)Call(ep, list);
    return StoreBytes(store_);
  }
};

// Defect 6: the store never shrank and nothing could delete a job. `lodge delete` refuses a
// RUNNING job and an unknown id with the reason (exit 1), removes an ended job's rows and
// outputs (its id then gives NOT_FOUND), `lodge prune --keep 1` removes all but the newest,
// and the store files shrink back.
TEST_F(RetentionTest, DeleteAndPruneRemoveRowsAndOutputsAndTheStoreShrinks) {
  Endpoints ep;
  auto c = StartCoordinator(&ep, "1");
  const std::string running = SubmitSong(ep);  // no worker yet: it stays RUNNING
  WatchUntil(ep, running, [](const v1::JobInfo& j) { return j.state() == v1::JOB_RUNNING; });
  auto [rc, err] = LodgeStderr({"delete", running, "--coordinator", ep.clients});
  EXPECT_EQ(rc, 1);
  EXPECT_NE(err.find("lodge delete: job " + running +
                     " is RUNNING; cancel it first (lodge cancel " + running + ")"),
            std::string::npos)
      << err;
  std::tie(rc, err) = LodgeStderr({"delete", "jnosuch00", "--coordinator", ep.clients});
  EXPECT_EQ(rc, 1);
  EXPECT_NE(err.find("lodge delete: no job jnosuch00"), std::string::npos) << err;
  std::tie(rc, err) = LodgeStderr({"prune", "--coordinator", ep.clients});
  EXPECT_EQ(rc, 2);
  EXPECT_NE(err.find("lodge prune: give --older-than DURATION, --keep N or both"),
            std::string::npos)
      << err;
  std::tie(rc, err) = LodgeStderr({"prune", "--keep", "-1", "--coordinator", ep.clients});
  EXPECT_EQ(rc, 2);
  EXPECT_NE(err.find("lodge prune: --keep: Value -1 not in range 0 to 2147483647"),
            std::string::npos)
      << err;

  auto w = StartWorker(ep, "w");
  std::vector<std::string> jobs = {running};
  for (int i = 0; i < 5; ++i) jobs.push_back(SubmitSong(ep));
  for (const std::string& job : jobs) {
    auto info = WaitTerminal(ep, job);
    ASSERT_TRUE(info.ok()) << info.status().ToString();
    ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
  }
  const uintmax_t full = StoreBytes(store_);

  // delete: rows, outputs and the id are gone; the others are untouched.
  const std::string doomed = jobs[1];
  ASSERT_GT(CountRows(store_, "results", doomed), 0);
  ASSERT_TRUE(std::filesystem::exists(dir_ + "/out/" + doomed));
  auto [drc, dout] = Lodge({"delete", doomed, "--coordinator", ep.clients});
  EXPECT_EQ(drc, 0) << dout;
  EXPECT_EQ(dout, doomed + " deleted\n");
  for (const char* table : {"jobs", "windows", "attempts", "results", "job_numerics"}) {
    EXPECT_EQ(CountRows(store_, table, doomed), 0) << table;
  }
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/out/" + doomed));
  auto gone = JobStatus(ep, doomed);
  EXPECT_EQ(gone.status().code(), StatusCode::kNotFound) << gone.status().ToString();
  std::tie(rc, err) = LodgeStderr({"status", doomed, "--coordinator", ep.clients});
  EXPECT_EQ(rc, 1);
  EXPECT_NE(err.find("no job " + doomed), std::string::npos) << err;
  std::tie(rc, err) = LodgeStderr({"delete", doomed, "--coordinator", ep.clients});
  EXPECT_EQ(rc, 1);
  EXPECT_NE(err.find("lodge delete: no job " + doomed), std::string::npos) << err;
  EXPECT_GT(CountRows(store_, "results", jobs[2]), 0);

  // prune --older-than 1h: none ended that long ago.
  auto [orc, oout] = Lodge({"prune", "--older-than", "1h", "--coordinator", ep.clients});
  EXPECT_EQ(orc, 0) << oout;
  EXPECT_EQ(oout, "");
  // prune --keep 1 (any age): every ended job but the most recently ended one.
  v1::ClientRequest list;
  list.mutable_list();
  auto listed = Call(ep, list);
  ASSERT_TRUE(listed.ok()) << listed.status().ToString();
  std::vector<std::pair<double, std::string>> ended;  // (finished, id)
  for (const auto& j : listed->list().jobs()) ended.emplace_back(j.finished_unix(), j.job_id());
  std::sort(ended.begin(), ended.end());
  ASSERT_EQ(ended.size(), jobs.size() - 1);
  const std::string keeper = ended.back().second;
  std::string expected;  // oldest first
  for (size_t i = 0; i + 1 < ended.size(); ++i) expected += ended[i].second + " deleted\n";
  auto [prc, pout] =
      Lodge({"prune", "--keep", "1", "--older-than", "0", "--coordinator", ep.clients});
  EXPECT_EQ(prc, 0) << pout;
  EXPECT_EQ(pout, expected);
  listed = Call(ep, list);
  ASSERT_TRUE(listed.ok()) << listed.status().ToString();
  ASSERT_EQ(listed->list().jobs_size(), 1);
  EXPECT_EQ(listed->list().jobs(0).job_id(), keeper);
  EXPECT_EQ(CountRows(store_, "results", ended.front().second), 0);
  auto kept = WaitTerminal(ep, keeper);
  ASSERT_TRUE(kept.ok());
  ExpectOutputMatchesSingleProcessRun(*kept);

  // The files shrink: 6 jobs' rows -> 1 job's (plus the schema's pages).
  const uintmax_t shrunk = TurnsUntilStoreAtMost(ep, full / 3);
  std::printf("RETENTION store_bytes_6_jobs=%ju store_bytes_per_job=%ju after_prune_keep_1=%ju\n",
              full, full / 6, shrunk);
  EXPECT_LE(shrunk, full / 3) << "the store did not shrink after the prune";
  c->Signal(SIGTERM);
  EXPECT_EQ(c->Wait(kExitMs), 0);
  // After a restart the pruned jobs stay gone.
  Endpoints same = ep;
  auto c2 = StartCoordinator(&same, "2");
  listed = Call(ep, list);
  ASSERT_TRUE(listed.ok()) << listed.status().ToString();
  EXPECT_EQ(listed->list().jobs_size(), 1);
  c2->Signal(SIGTERM);
  EXPECT_EQ(c2->Wait(kExitMs), 0);
  w->Signal(SIGTERM);
  EXPECT_EQ(w->Wait(kExitMs), 0);
}

// Defect 6: each finished job's features stayed in RAM (30 -> 127 MiB after 200 short jobs).
// With --keep-finished 30 the coordinator's resident memory after 200 short jobs (300 frames,
// two windows: about 160 KB of features and tasks each while they wait) is within 4 MiB of that
// after 50, and ended jobs beyond the 30 newest are gone. Also prints the memory of a job
// (the 1553-frame song) waiting for workers.
TEST_F(RetentionTest, MemoryDoesNotGrowWithFinishedJobs) {
  // kKeep > kBatch: a job is never pruned before the test has seen it end.
  constexpr int kBatch = 25, kBatches = 8, kWaiting = 25, kKeep = 30, kShortFrames = 300;
  Endpoints ep;
  auto c = StartCoordinator(&ep, "1", {"--keep-finished", std::to_string(kKeep)});
  auto submit_batch = [&](int n, int frames) {
    std::vector<std::string> ids;
    for (int i = 0; i < n; ++i) {
      v1::ClientRequest req;
      *req.mutable_submit()->mutable_spec() = SubmittedSpec();
      if (frames != kSongFrames) {
        const auto npy = FakeFeaturesNpy(frames, static_cast<uint32_t>(i));
        req.mutable_submit()->mutable_spec()->set_features_npy(std::string(npy.begin(), npy.end()));
      }
      auto reply = Call(ep, req);
      EXPECT_TRUE(reply.ok()) << reply.status().ToString();
      if (reply.ok()) ids.push_back(reply->submit().job_id());
    }
    return ids;
  };
  auto wait_all = [&](const std::vector<std::string>& ids) {
    for (const std::string& id : ids) {
      auto info = WaitTerminal(ep, id);
      ASSERT_TRUE(info.ok()) << info.status().ToString();
      ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
    }
  };
  // Jobs waiting for a worker (planned: they hold their window tasks).
  const long idle = RssKiB(c->pid());
  std::vector<std::string> waiting = submit_batch(kWaiting, kSongFrames);
  for (const std::string& id : waiting) {
    WatchUntil(ep, id, [](const v1::JobInfo& j) { return j.state() == v1::JOB_RUNNING; });
  }
  const long with_waiting = RssKiB(c->pid());
  auto w = StartWorker(ep, "w", -1, "model-a", {}, {"--capacity", "2"});
  ASSERT_NO_FATAL_FAILURE(wait_all(waiting));
  long after_50 = -1;
  for (int b = 0; b < kBatches; ++b) {
    ASSERT_NO_FATAL_FAILURE(wait_all(submit_batch(kBatch, kShortFrames)));
    if (b == 1) after_50 = RssKiB(c->pid());
  }
  const long after_200 = RssKiB(c->pid());
  std::printf(
      "MEMORY rss_idle_kib=%ld per_waiting_job_kib=%ld rss_after_50_jobs_kib=%ld "
      "rss_after_200_jobs_kib=%ld store_bytes=%ju\n",
      idle, (with_waiting - idle) / kWaiting, after_50, after_200, StoreBytes(store_));
  EXPECT_LT(after_200 - after_50, 4 * 1024) << "coordinator memory grows with finished jobs";
  v1::ClientRequest list;
  list.mutable_list();
  // Jobs that ended within the last second wait for the next sweep, which the policy runs
  // within kRetentionSweep (10 s) at the latest: ask until it has run (no sleep: each ask is
  // a round trip to the coordinator), bounded by a generous deadline.
  StatusOr<v1::ClientReply> listed = Call(ep, list);
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (listed.ok() && listed->list().jobs_size() > kKeep &&
         std::chrono::steady_clock::now() < give_up) {
    listed = Call(ep, list);
  }
  ASSERT_TRUE(listed.ok()) << listed.status().ToString();
  EXPECT_EQ(listed->list().jobs_size(), kKeep) << "--keep-finished " << kKeep;
  c->Signal(SIGTERM);
  EXPECT_EQ(c->Wait(kExitMs), 0);
  w->Signal(SIGTERM);
  EXPECT_EQ(w->Wait(kExitMs), 0);
}

// A bad --keep-finished is a usage error naming the flag.
TEST_F(RetentionTest, KeepFinishedNeedsADurationOrACount) {
  Endpoints ep;
  auto c =
      StartCoordinator(&ep, "1", {"--keep-finished", "7 days"}, {}, /*expect_listening=*/false);
  EXPECT_EQ(c->Wait(kExitMs), 2);
  const std::string err = FileText(dir_ + "/coordinator-1.log");
  EXPECT_NE(err.find("--keep-finished 7 days: expected a duration such as 30s, 500ms, 2m, 1h or "
                     "7d (or a count of jobs such as 1000)"),
            std::string::npos)
      << err;
}

// Issue 10 leftover: the numerics pin lived in memory only, so after a coordinator restart a
// worker with other numerics was given the rest of a job whose first windows came from
// another (its output then mixes fingerprints). Now the pin is in the store: worker b (other
// numerics) gets none of the job's windows and its status says why; worker c (the numerics of
// the first windows) finishes it byte-identical.
TEST_F(RetentionTest, NumericsPinSurvivesACoordinatorRestart) {
  Endpoints ep;
  auto c = StartCoordinator(&ep, "1", {"--numerics-wait", "200ms"});
  auto a = StartWorker(ep, "a", /*block_window=*/3);
  const std::string job = SubmitSong(ep);
  // Capacity 1: windows 0-2 are done by a before window 3 is dispatched to it.
  ASSERT_TRUE(a->ReadLineStartingWith("STARTED " + job + " 3 1", kStartMs)) << a->output();
  c->Signal(SIGKILL);
  EXPECT_EQ(c->Wait(kExitMs), 128 + SIGKILL);
  a->Signal(SIGKILL);
  EXPECT_EQ(a->Wait(kExitMs), 128 + SIGKILL);
  Endpoints same = ep;
  c = StartCoordinator(&same, "2", {"--numerics-wait", "200ms"});
  auto b = StartWorker(ep, "b", -1, "model-a",
                       {"LODGE_FAKE_NUMERICS=isa=other;precision=fp32;libs=worker"});
  const v1::JobInfo waiting = WatchUntil(
      ep, job, [](const v1::JobInfo& j) { return !j.waiting().empty() || j.state() > 2; });
  EXPECT_EQ(waiting.state(), v1::JOB_RUNNING);
  EXPECT_NE(waiting.waiting().find("no connected worker has numerics"), std::string::npos)
      << waiting.DebugString();
  auto cw = StartWorker(ep, "c");
  auto info = WaitTerminal(ep, job);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
  ExpectOutputMatchesSingleProcessRun(*info);
  EXPECT_EQ(info->window_numerics_size(), 1) << info->DebugString();
  b->Signal(SIGTERM);  // its stdout ends: every line it printed is read
  EXPECT_FALSE(b->ReadLineStartingWith("STARTED " + job, kExitMs)) << b->output();
  EXPECT_EQ(b->Wait(kExitMs), 0);
  for (const auto& at : Attempts(job)) {
    EXPECT_NE(at.worker, "b") << "window " << at.idx << " ran on the other numerics";
  }
  c->Signal(SIGTERM);
  EXPECT_EQ(c->Wait(kExitMs), 0);
}

}  // namespace
}  // namespace lodge::testing
