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
// Thread safety: not thread-safe; owned by the coordinator's server thread.
#ifndef LODGE_COORDINATOR_SCHEDULER_H_
#define LODGE_COORDINATOR_SCHEDULER_H_

#include <array>
#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "common/base/status.h"
#include "common/transport/clock.h"
#include "coordinator/job_backend.h"
#include "coordinator/finish_job.h"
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
  // The global stage finished (or failed) for `job_id`.
  void OnPlanned(const std::string& job_id, StatusOr<PlannedJob> planned);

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
  std::vector<v1::JobInfo> List(int total_capacity) const;
  StatusOr<std::string> OutputPath(const std::string& job_id) const;
  // Segment cancellations to send: (worker identity, segment).
  std::vector<std::pair<std::string, v1::SegmentRef>> TakeCancels();
  // Jobs whose windows are all done, for WriteFinishedJob off the server thread.
  std::vector<FinishRequest> TakeFinishes();
  // WriteFinishedJob's outcome for `job_id`: SUCCEEDED with the .npy path, or FAILED.
  void OnFinished(const std::string& job_id, const StatusOr<std::string>& output_path);
  // The earliest running-window deadline, for the server's poll timeout.
  transport::Clock::TimePoint NextDeadline() const;
  // O(jobs + windows of running jobs); scheduler_counts.cc.
  SchedulerCounts Counts() const;

 private:
  struct Window {
    std::string task;  // serialized SegmentTask (job_id and window_index set, attempt 0)
    bool done = false;
    bool running = false;
    int attempts = 0;   // attempts started (numbering continues across restarts)
    int failures = 0;   // attempts that failed (counted against max_attempts)
    int attempt = 0;    // the running attempt
    std::string worker; // its worker identity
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
  };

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
  v1::JobInfo ToInfo(const Job& job, int total_capacity) const;

  JobStore* store_;
  const JobBackend* backend_;
  const transport::Clock* clock_;
  SchedulerOptions options_;
  std::map<std::string, Job> jobs_;
  std::deque<std::pair<std::string, int>> pending_;
  std::vector<std::pair<std::string, v1::SegmentRef>> cancels_;
  std::vector<FinishRequest> finishes_;
  // Every running window by deadline (deadline, job id, window index): ExpireDeadlines and
  // NextDeadline cost O(log n) per loop turn instead of a scan of every job's windows.
  std::set<std::tuple<transport::Clock::TimePoint, std::string, int>> deadlines_;
};

}  // namespace lodge::coordinator

#endif  // LODGE_COORDINATOR_SCHEDULER_H_
