// JobStore: the coordinator's durable record of jobs, windows, attempts and results in SQLite
// (WAL journal, synchronous=FULL: a committed result survives kill -9 and power loss).
//
// Schema (version 2, created on first open; a version-1 store gains plan_attempts):
//   jobs(id PK, song, state, spec BLOB, plan BLOB, num_windows, error_code, error_message,
//        created_unix, finished_unix, output_path, plan_attempts, started_unix)
//   windows(job_id, idx, task BLOB, done, PK(job_id, idx))
//   attempts(job_id, idx, attempt, worker, started_unix, finished_unix, outcome, reason,
//            compute_seconds, PK(job_id, idx, attempt))
//            outcome: running|ok|failed|lost|timeout|cancelled|handed_back|interrupted
//            (interrupted: ended by the coordinator itself -- a restart or a stall -- and, like
//            handed_back, not counted against the window's max_attempts)
//   results(job_id, idx, motion BLOB (serialized lodge.v1.Tensor), PK(job_id, idx))
//   job_numerics(job_id, numerics, PK(job_id, numerics)): the numerics fingerprints of the
//            workers whose results were accepted (numerics_pin.h: the pin survives a restart)
// Retention: auto_vacuum=INCREMENTAL (an older store is converted by one VACUUM at open), so
// DeleteJobs frees pages that IncrementalVacuum then returns to the file system a bounded
// number at a time (the caller's loop is never blocked for long).
//   global_windows(job_id, idx, task BLOB (lodge.v1.GlobalTask), done, motion BLOB, PK(job_id,
//            idx)): the global windows of a QUEUED job under `--global-stage workers`; their
//            attempts are rows of `attempts` with idx = GlobalAttemptIdx(g) = -1 - g. (Added
//            to version 2 by CREATE IF NOT EXISTS: older builds ignore it.)
//   jobs.started_unix: when the job's first global stage started (JobInfo.started_unix; 0
//            before). Added to version 2 by ALTER TABLE at open: older builds, which name
//            their columns, ignore it.
// A result and its window's done flag and attempt outcome are written in one transaction, so
// after a crash a window is either done with its result or not done.
//
// Transactions: every multi-statement write is one JobStore::Transaction (BEGIN IMMEDIATE ..
// COMMIT, rolled back unless committed; inside an open transaction a SAVEPOINT, so it undoes
// only itself). A JobStore::Batch groups every write until its Commit() into one transaction:
// the coordinator opens one per loop tick, so a tick's results, attempts and state changes
// cost one WAL commit (one fsync with synchronous=FULL) instead of one each
// (bench/cluster_sim). A write that fails inside a batch is rolled back alone and reported as
// before; a failed batch COMMIT loses that tick's writes (reported by Commit(); the windows
// they marked done are missing in the store, so their job fails at stitching with DATA_LOSS
// and `lodge retry` recomputes exactly those). The statements of the per-segment path are
// prepared once per store (Prepared()).
//
// Thread safety: not thread-safe; owned by the coordinator's server thread.
#ifndef LODGE_COORDINATOR_JOB_STORE_H_
#define LODGE_COORDINATOR_JOB_STORE_H_

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common/base/status.h"

struct sqlite3;
struct sqlite3_stmt;

namespace lodge::coordinator {

// Job states as stored (the names of lodge.v1.JobState without the prefix).
enum class StoredJobState {
  kQueued = 1,
  kRunning = 2,
  kSucceeded = 3,
  kFailed = 4,
  kCancelled = 5
};
bool IsTerminal(StoredJobState s);

struct JobRow {
  std::string id;
  std::string song;
  StoredJobState state = StoredJobState::kQueued;
  std::string spec;  // serialized lodge.v1.JobSpec
  std::string plan;  // JobBackend plan; empty until planned
  int num_windows = 0;
  int error_code = 0;
  std::string error_message;
  double created_unix = 0;
  double finished_unix = 0;
  std::string output_path;
  int plan_attempts = 0;    // global stages started (a crash mid-stage leaves it counted)
  double started_unix = 0;  // the first global stage's start (kept by restarts and retries)
  // Counted by LoadJobs from the windows and attempts tables (for jobs whose windows are not
  // loaded into memory after a restart: their status still shows them).
  int windows_done = 0;
  int retries = 0;  // attempts beyond the first, summed over windows
};

struct WindowRow {
  int idx = 0;
  std::string task;  // serialized lodge.v1.SegmentTask (without attempt)
  bool done = false;
  int attempts = 0;  // attempts started so far
};

// The attempts-table idx of global window g (negative: apart from the local windows').
inline int GlobalAttemptIdx(int g) { return -1 - g; }

struct GlobalWindowRow {
  int idx = 0;
  std::string task;  // serialized lodge.v1.GlobalTask (without attempt)
  bool done = false;
  int attempts = 0;  // attempts started so far
  int failures = 0;  // of them failed | timeout | lost
};

struct AttemptRow {
  int idx = 0;
  int attempt = 0;
  std::string worker;
  std::string outcome;
  std::string reason;
};

class JobStore {
 public:
  // Opens or creates the database at `path` (":memory:" for a throwaway store). A file that
  // is an SQLite database but not a lodge job store (tables of its own, no lodge schema
  // version) is refused with FAILED_PRECONDITION before anything in it is changed.
  static StatusOr<std::unique_ptr<JobStore>> Open(const std::string& path);
  ~JobStore();
  JobStore(const JobStore&) = delete;
  JobStore& operator=(const JobStore&) = delete;

  Status CreateJob(const JobRow& job);
  // Stores the plan and one window row per task; moves the job to RUNNING.
  Status SavePlan(const std::string& job_id, const std::string& plan,
                  const std::vector<std::string>& tasks);
  Status SetJobState(const std::string& job_id, StoredJobState state, int error_code,
                     const std::string& error_message, double finished_unix,
                     const std::string& output_path);
  Status StartAttempt(const std::string& job_id, int idx, int attempt, const std::string& worker,
                      double now_unix);
  // Closes a running attempt with a non-ok outcome.
  Status EndAttempt(const std::string& job_id, int idx, int attempt, const std::string& outcome,
                    const std::string& reason, double now_unix);
  // One transaction: results row, window done, attempt ok.
  Status SaveResult(const std::string& job_id, int idx, int attempt, const std::string& motion,
                    double compute_seconds, double now_unix);
  // Marks every attempt still 'running' as 'interrupted' (called once at start-up).
  Status CloseRunningAttempts(const std::string& reason, double now_unix);
  // Counts one more global-stage start of a QUEUED job (before it starts, so a crash during
  // it is counted too); the job's started_unix becomes `now_unix` unless already set.
  Status CountPlanAttempt(const std::string& job_id, double now_unix);
  Status ResetPlanAttempts(const std::string& job_id);

  // `--global-stage workers`: the global tasks of a QUEUED job. Rows already stored (a restart
  // or a retry planning it again) are kept with their results.
  Status SaveGlobalTasks(const std::string& job_id, const std::vector<std::string>& tasks);
  // One transaction: the window's motion and done flag, its attempt (GlobalAttemptIdx) ok.
  Status SaveGlobalResult(const std::string& job_id, int g, int attempt, const std::string& motion,
                          double compute_seconds, double now_unix);
  StatusOr<std::vector<GlobalWindowRow>> LoadGlobalWindows(const std::string& job_id);
  // The stored motions (serialized lodge.v1.Tensor) in window order; DATA_LOSS if one misses.
  StatusOr<std::vector<std::string>> LoadGlobalResults(const std::string& job_id);

  StatusOr<std::vector<JobRow>> LoadJobs(bool unfinished_only);
  StatusOr<JobRow> LoadJob(const std::string& job_id);
  StatusOr<std::vector<WindowRow>> LoadWindows(const std::string& job_id);
  StatusOr<std::vector<std::string>> LoadResults(const std::string& job_id);  // window order
  StatusOr<std::vector<AttemptRow>> LoadAttempts(const std::string& job_id);

  // Retention (coordinator --keep-finished, lodge prune/delete): every row of the jobs, in
  // one transaction.
  Status DeleteJobs(const std::vector<std::string>& job_ids);
  // Returns at most `max_pages` free pages to the file system; once none are left, checkpoints
  // and truncates the WAL. Returns the free pages still left (0: the files are at their size).
  StatusOr<int64_t> IncrementalVacuum(int max_pages);
  // The numerics of a job's accepted results (job_numerics; numerics_pin.h).
  Status RecordNumerics(const std::string& job_id, const std::string& numerics);
  StatusOr<std::vector<std::string>> LoadNumerics(const std::string& job_id);

  const std::string& path() const { return path_; }

  // One transaction for every write until Commit() (or destruction); nested batches join the
  // outer one. If BEGIN fails, the writes commit one by one as without a batch.
  class Batch {
   public:
    explicit Batch(JobStore* store);
    ~Batch();
    Batch(const Batch&) = delete;
    Batch& operator=(const Batch&) = delete;
    Status Commit();

   private:
    JobStore* store_;
    bool open_ = false;
  };

 private:
  // One write transaction (or a savepoint inside an open one): rolled back unless committed.
  class Transaction {
   public:
    explicit Transaction(JobStore* store);
    ~Transaction();
    Transaction(const Transaction&) = delete;
    Transaction& operator=(const Transaction&) = delete;
    const Status& status() const { return status_; }  // of BEGIN / SAVEPOINT
    Status Commit();

   private:
    JobStore* store_;
    bool nested_ = false, done_ = false;
    Status status_;
  };

  JobStore(sqlite3* db, std::string path) : db_(db), path_(std::move(path)) {}
  Status Exec(const char* sql);
  Status Error(const std::string& what) const;
  Status EnsureIncrementalVacuum();
  void RollbackIfOpen(bool nested);
  // `sql` prepared once per store (nullptr if it does not compile; Stmt then reports it).
  sqlite3_stmt* Prepared(const char* sql);

  sqlite3* db_;
  std::string path_;
  std::map<std::string, sqlite3_stmt*> prepared_;
};

}  // namespace lodge::coordinator

#endif  // LODGE_COORDINATOR_JOB_STORE_H_
