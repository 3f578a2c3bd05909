// Scheduler: the job and window state machine of the coordinator (proto/README.md, "Job
// lifecycle"). It owns the in-memory view of every job, writes every transition to the
// JobStore before acting on it, and decides which window goes to which worker.
//
//   job:    QUEUED --plan ok--> RUNNING --all windows done, outputs written--> SUCCEEDED
//           QUEUED/RUNNING --plan error | window out of attempts | stitch error--> FAILED
//           QUEUED/RUNNING --cancel--> CANCELLED
//   window: pending --AssignWork--> running(attempt a, worker w, deadline) --result--> done
//           running --worker lost | deadline | handed back | retryable error--> pending
//                     (or the job FAILS once max_attempts attempts have failed)
//
// Windows are dispatched in submission order (job, then window index) to the least-busy
// worker whose model hash equals the backend's. A result is accepted only from the worker its
// attempt was sent to, for an attempt still outstanding on it (worker_registry.h); then for a
// window that is not done yet, from any of its attempts (results are deterministic), and a
// duplicate of a done window is dropped. A result for an attempt the sender was never sent, or
// a result of the wrong shape, is a lie: OnResult returns PERMISSION_DENIED and the server
// disconnects that worker (its outstanding windows are requeued). Every
// attempt gets a row in the store; Recover() resumes every unfinished job after a restart and
// never re-runs a done window. Messages the server must send as a consequence (cancel a
// segment on a worker) are queued in TakeCancels(); jobs whose windows are all done are queued
// in TakeFinishes() for the server to stitch and write off its thread (finish_job.h), and
// OnFinished() ends them. A job cancelled meanwhile stays cancelled.
//
// Global stage on workers (SchedulerOptions.global_on_workers, proto/README.md §5.7): a QUEUED
// job first holds its global windows in `windows` (global_stage = true), dispatched only to
// workers with the global-task capability and otherwise handled by the same code (attempts,
// deadlines, retries, cancels, capacity, lies; attempts stored at GlobalAttemptIdx). Once all
// are done, TakeGlobalBuilds() hands their motions to the server, which runs
// JobBackend::PlanFromGlobal off its thread and calls OnPlanned(): the windows are then the
// local windows, as after an ordinary global stage. One NumericsPin covers both stages.
//
// Thread safety: not thread-safe; owned by the coordinator's server thread.
#ifndef LODGE_COORDINATOR_SCHEDULER_H_
#define LODGE_COORDINATOR_SCHEDULER_H_

#include <array>
#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "common/base/status.h"
#include "common/transport/clock.h"
#include "coordinator/finish_job.h"
#include "coordinator/job_backend.h"
#include "coordinator/job_store.h"
#include "coordinator/numerics_pin.h"
#include "coordinator/worker_registry.h"
#include "lodge/v1/client.pb.h"
#include "lodge/v1/worker.pb.h"

namespace lodge::coordinator {

struct SchedulerOptions {
  // A segment not answered within this time is abandoned and retried. The default allows a
  // full-size local window on a slow CPU (spec §1.9: 50 DDIM steps x 2 passes).
  std::chrono::milliseconds segment_deadline{std::chrono::minutes(30)};
  // A window whose attempts failed this many times fails its job (with the last reason).
  int max_attempts = 3;
  // Stitched outputs go to <output_dir>/<job_id>/<song>.npy.
  std::string output_dir = "lodge-output";
  // A QUEUED job whose global stage was started this many times without ending (the
  // coordinator died during it, e.g. killed for memory) is FAILED at start-up, not planned
  // again: no crash loop.
  int max_plan_attempts = 3;
  // Numerics (numerics_pin.h): a job's windows stay on one worker numerics fingerprint unless
  // allow_mixed_numerics; a job that waited this long for such a worker says so in its status.
  bool allow_mixed_numerics = false;
  std::chrono::milliseconds numerics_wait{std::chrono::seconds(60)};
  // Retention (coordinator --keep-finished; retention.cc): ended jobs are deleted -- store rows
  // and output directory -- once they ended this long ago, or beyond this many most recently
  // ended ones. Unset: kept until `lodge prune` / `lodge delete`.
  std::optional<std::chrono::milliseconds> keep_finished_for;
  std::optional<int> keep_finished_count;
  // `lodge-coordinator --global-stage workers`: global windows become worker tasks.
  bool global_on_workers = false;
};

// Counts for the metrics endpoint (coordinator/metrics.h): jobs by StoredJobState (index
// state - 1), and the windows of running jobs waiting / out on a worker / done (all jobs).
struct SchedulerCounts {
  std::array<int64_t, 5> jobs{};
  int64_t windows_pending = 0, windows_running = 0, windows_done = 0;
};

struct Dispatch {
  std::string worker_identity;
  v1::SegmentTask task;
  std::optional<v1::GlobalTask> global;  // set: send this global task instead of `task`
};

// A job whose global windows are all done (global stage on workers): the inputs of
// JobBackend::PlanFromGlobal.
struct GlobalBuild {
  std::string job_id;
  v1::JobSpec spec;                 // with its features
  std::vector<v1::Tensor> motions;  // GlobalResult.motion per global window, in order
};

class Scheduler {
 public:
  // `store`, `backend` and `clock` must outlive the scheduler.
  Scheduler(JobStore* store, const JobBackend* backend, const transport::Clock* clock,
            SchedulerOptions options);

  // Loads every job from the store; returns the ids of jobs that still need the global stage.
  // A job whose rows are bad (unknown state, window index out of range) is FAILED with the
  // reason (DATA_LOSS); the other jobs resume.
  StatusOr<std::vector<std::string>> Recover();

  // Validates and records a new job (QUEUED); the caller runs the global stage on it.
  StatusOr<std::string> Submit(const v1::JobSpec& spec);
  StatusOr<v1::JobSpec> SpecOf(const std::string& job_id) const;
  // The caller starts a global stage of `job_id` now: counted in the store (max_plan_attempts),
  // and the job's first start kept as its JobInfo.started_unix (in the store: after a restart
  // too; removed with the job by Delete / Prune).
  Status PlanStarted(const std::string& job_id, double now_unix);
  // The global stage finished (or failed) for `job_id`.
  void OnPlanned(const std::string& job_id, StatusOr<PlannedJob> planned);
  // Global stage on workers: JobBackend::PlanGlobal's tasks (or error) for a QUEUED job. Stored
  // global windows (a restart, a retry) keep their results; the others are queued.
  void OnGlobalPlanned(const std::string& job_id, StatusOr<std::vector<v1::GlobalTask>> tasks);
  // As OnResult, for a GlobalResult.
  Status OnGlobalResult(const std::string& identity, WorkerRegistry& registry,
                        const v1::GlobalResult& result);
  // Jobs whose global windows are all done, for PlanFromGlobal off the server thread.
  std::vector<GlobalBuild> TakeGlobalBuilds();

  // Assigns pending windows to free workers; records the attempts.
  std::vector<Dispatch> AssignWork(WorkerRegistry& registry);
  // OK, or PERMISSION_DENIED naming the worker and the attempt when it lied (see above).
  Status OnResult(const std::string& identity, WorkerRegistry& registry,
                  const v1::SegmentResult& result);
  // The worker is gone (evicted, disconnected, handed back everything): requeue its windows.
  // `outcome` "handed_back" or "interrupted" (the coordinator's own stall) counts no failure;
  // "lost" counts one per window against max_attempts.
  void OnWorkerLost(const std::string& identity, const std::string& outcome,
                    const std::string& reason);
  // Abandons running windows past their deadline (cancel messages are queued).
  void ExpireDeadlines();
  StatusOr<v1::JobInfo> Cancel(const std::string& job_id, WorkerRegistry& registry);
  // `lodge retry`: a FAILED job runs again from what the store holds -- windows with a result
  // are kept, the others are requeued with fresh budgets, and a job whose windows are all done
  // only has its outputs written (a full disk, since freed). True when the job was never
  // planned (QUEUED again: the caller runs the global stage). FAILED_PRECONDITION otherwise.
  StatusOr<bool> Retry(const std::string& job_id);

  StatusOr<v1::JobInfo> Info(const std::string& job_id, int total_capacity) const;
  // Every job, oldest first (created_unix, then id).
  std::vector<v1::JobInfo> List(int total_capacity) const;
  // The same order, a page: at most `limit` jobs that come after the key (created_unix, id)
  // `after` (nullopt: from the first job). *more: whether jobs remain after the page.
  struct ListKey {
    double created_unix = 0;
    std::string id;
  };
  std::vector<v1::JobInfo> ListPage(int total_capacity, const std::optional<ListKey>& after,
                                    size_t limit, bool* more) const;
  StatusOr<std::string> OutputPath(const std::string& job_id) const;
  // Segment cancellations to send: (worker identity, segment).
  std::vector<std::pair<std::string, v1::SegmentRef>> TakeCancels();
  // Jobs whose windows are all done, for WriteFinishedJob off the server thread.
  std::vector<FinishRequest> TakeFinishes();
  // WriteFinishedJob's outcome for `job_id`: SUCCEEDED with the .npy path, or FAILED.
  void OnFinished(const std::string& job_id, const StatusOr<std::string>& output_path);
  // Retention (retention.cc; proto/README.md "Retention"). Delete: an ended job's store rows
  // and output directory; NOT_FOUND for an unknown id, FAILED_PRECONDITION for a job that has
  // not ended (cancel it first) or is still writing its outputs.
  Status Delete(const std::string& job_id);
  // Deletes the ended jobs that ended at least `older_than_s` ago and are not among the `keep`
  // most recently ended (an unset limit does not restrict; both unset: INVALID_ARGUMENT).
  // Returns their ids, oldest first.
  StatusOr<std::vector<std::string>> Prune(std::optional<double> older_than_s,
                                           std::optional<int> keep);
  // Once per server-loop turn: the --keep-finished policy (a sweep when a job ended, at most
  // once a second, and every kRetentionSweep), and a bounded step of store shrinking after
  // deletions (JobStore::IncrementalVacuum).
  void ApplyRetention();
  // After each loop tick's batch commit (JobStore::Batch): if it failed, the jobs whose plans
  // or results were written in that tick end FAILED with the store's reason (their in-memory
  // windows claim what the store lost); `lodge retry` recomputes what the store lacks.
  void OnStoreCommit(const Status& commit);
  // The earliest running-window deadline, for the server's poll timeout.
  transport::Clock::TimePoint NextDeadline() const;
  // O(jobs + windows of running jobs); scheduler_counts.cc.
  SchedulerCounts Counts() const;

 private:
  struct Window {
    std::string task;  // serialized SegmentTask (job_id and window_index set, attempt 0)
    bool done = false;
    bool running = false;
    int attempts = 0;    // attempts started (numbering continues across restarts)
    int failures = 0;    // attempts that failed (counted against max_attempts)
    int attempt = 0;     // the running attempt
    std::string worker;  // its worker identity
    transport::Clock::TimePoint started, deadline;
  };
  struct Job {
    JobRow row;
    std::vector<Window> windows;
    int done = 0;
    bool finishing = false;  // queued in finishes_ / its outputs being written
    double compute_seconds_sum = 0;
    int compute_count = 0;
    NumericsPin numerics;  // which workers may take its windows; the numerics of its results
    // Global stage on workers: `windows` are the global windows (until OnPlanned).
    bool global_stage = false;
    bool global_build_queued = false;   // in global_builds_ / PlanFromGlobal running
    bool global_computed = false;       // a global result was accepted (keeps the pin)
    bool fresh_global_budgets = false;  // `lodge retry`: stored global failures are forgiven
    std::optional<std::string>
        global_numerics;  // of the workers whose global results were accepted
  };
  // The identity of an attempt the scheduler sends: task kind, job, window, attempt.
  struct ResultRef {
    bool global = false;
    std::string job_id;
    int idx = 0;
    int attempt = 0;
  };
  // OnResult / OnGlobalResult: the shared acceptance rules (see the class comment).
  Status AcceptResult(const std::string& identity, WorkerRegistry& registry, const ResultRef& ref,
                      const v1::Tensor& motion, const v1::Error& error, double compute_seconds);
  // The window's task shape and its result values, or why not (wrong_shape: a lie).
  StatusOr<std::vector<float>> ResultValues(const Job& job, int idx,
                                            const v1::Tensor& motion) const;
  // The attempts-table index of window `idx` (GlobalAttemptIdx in the global stage).
  static int StoreIdx(const Job& job, int idx);
  static std::string KeyOf(const Job& job, int idx, int attempt);
  // Queues a cancel of window idx's running attempt on its worker.
  void QueueCancel(const Job& job, int idx, const Window& w);
  // All global windows done: queue the job's GlobalBuild (or fail it).
  void QueueGlobalBuild(Job& job);

  Job* FindActive(const std::string& job_id);
  // A RUNNING job's windows and failure counts from the store; DATA_LOSS for a bad row.
  Status LoadRunningJob(Job& job);
  // A free worker for the next window of `job` (its numerics pin), or nullptr.
  WorkerEntry* PickWorker(Job& job, WorkerRegistry& registry);
  // The window is no longer running (its deadline entry goes too).
  void Release(const std::string& job_id, int idx, Window& w);
  // An attempt of window `idx` ended badly; requeue or fail the job.
  void AttemptFailed(Job& job, int idx, const std::string& outcome, const Status& why,
                     bool retryable);
  void FailJob(Job& job, const Status& why);
  // Queues the job's FinishRequest (or fails it if its stored results are incomplete).
  void FinishJob(Job& job);
  void EndJob(Job& job, StoredJobState state, const Status& why, const std::string& output);
  // Deletes ended jobs (store rows in batches, output directories, memory); retention.cc.
  Status DeleteEnded(const std::vector<std::string>& job_ids);
  v1::JobInfo ToInfo(const Job& job, int total_capacity) const;

  JobStore* store_;
  const JobBackend* backend_;
  const transport::Clock* clock_;
  SchedulerOptions options_;
  std::map<std::string, Job> jobs_;
  std::deque<std::pair<std::string, int>> pending_;
  std::vector<std::pair<std::string, v1::SegmentRef>> cancels_;
  std::vector<FinishRequest> finishes_;
  // Retention state (retention.cc).
  bool job_ended_since_sweep_ = false;
  bool store_has_free_pages_ = false;
  transport::Clock::TimePoint last_sweep_{};
  std::vector<GlobalBuild> global_builds_;
  // Every running window by deadline (deadline, job id, window index): ExpireDeadlines and
  // NextDeadline cost O(log n) per loop turn instead of a scan of every job's windows.
  std::set<std::tuple<transport::Clock::TimePoint, std::string, int>> deadlines_;
  // Jobs whose plan or results were written in the current loop tick (OnStoreCommit).
  std::set<std::string> written_this_tick_;
};

}  // namespace lodge::coordinator

#endif  // LODGE_COORDINATOR_SCHEDULER_H_
