// The global stage on workers (scheduler.h, "Global stage on workers"; proto/README.md §5.7):
// a QUEUED job's global windows from PlanGlobal into the scheduler, their results, and the
// hand-off to PlanFromGlobal once all are done. Dispatch, deadlines, retries, cancels and
// lies are the scheduler's ordinary window code (the windows are in Job::windows).
#include "common/base/logging.h"
#include "coordinator/scheduler.h"

namespace lodge::coordinator {

void Scheduler::OnGlobalPlanned(const std::string& job_id,
                                StatusOr<std::vector<v1::GlobalTask>> tasks) {
  Job* job = FindActive(job_id);
  if (job == nullptr || job->row.state != StoredJobState::kQueued || job->global_stage) return;
  if (!tasks.ok()) return FailJob(*job, tasks.status().WithContext("global stage"));
  if (tasks->empty())
    return FailJob(*job, FailedPreconditionError("the song has no global windows"));
  std::vector<std::string> bytes(tasks->size());
  for (size_t g = 0; g < tasks->size(); ++g) {
    v1::GlobalTask& t = (*tasks)[g];
    t.set_job_id(job_id);
    t.set_window_index(static_cast<int>(g));
    t.set_attempt(0);
    t.SerializeToString(&bytes[g]);
  }
  if (Status st = store_->SaveGlobalTasks(job_id, bytes); !st.ok()) return FailJob(*job, st);
  written_this_tick_.insert(job_id);
  // Planning ended: a restart while workers sample the windows is no crash of the planner.
  if (Status st = store_->ResetPlanAttempts(job_id); !st.ok()) {
    GetLogger("coordinator")->error("{}", st.ToString());
  }
  auto rows = store_->LoadGlobalWindows(job_id);
  if (!rows.ok()) return FailJob(*job, rows.status());
  if (rows->size() != bytes.size()) {
    return FailJob(*job, DataLossError("job store " + store_->path() + " holds " +
                                       std::to_string(rows->size()) + " global windows of job " +
                                       job_id + ", its plan " + std::to_string(bytes.size())));
  }
  job->windows.assign(rows->size(), Window{});
  job->done = 0;
  job->global_stage = true;
  for (size_t g = 0; g < rows->size(); ++g) {
    const GlobalWindowRow& row = (*rows)[g];
    if (row.idx != static_cast<int>(g)) {
      job->global_stage = false;
      job->windows.clear();
      return FailJob(*job,
                     DataLossError("job store " + store_->path() + ": job " + job_id +
                                   " global window " + std::to_string(row.idx) + " out of order"));
    }
    Window& w = job->windows[g];
    w.task = row.task;
    w.done = row.done;
    w.attempts = row.attempts;
    w.failures = job->fresh_global_budgets ? 0 : row.failures;
    if (w.done) {
      ++job->done;
    } else {
      pending_.emplace_back(job_id, static_cast<int>(g));
    }
  }
  job->fresh_global_budgets = false;
  GetLogger("coordinator")
      ->info("job {}: {} global windows for workers ({} stored)", job_id, job->windows.size(),
             job->done);
  if (job->done == static_cast<int>(job->windows.size())) QueueGlobalBuild(*job);
}

Status Scheduler::OnGlobalResult(const std::string& identity, WorkerRegistry& registry,
                                 const v1::GlobalResult& result) {
  return AcceptResult(identity, registry,
                      {true, result.job_id(), result.window_index(), result.attempt()},
                      result.motion(), result.error(), result.compute_seconds());
}

void Scheduler::QueueGlobalBuild(Job& job) {
  if (job.global_build_queued) return;
  auto fail = [&](const Status& st) { FailJob(job, st.WithContext("global stage")); };
  auto stored = store_->LoadGlobalResults(job.row.id);
  if (!stored.ok()) return fail(stored.status());
  GlobalBuild build;
  build.job_id = job.row.id;
  if (!build.spec.ParseFromString(job.row.spec)) {
    return fail(DataLossError("corrupt stored spec of job " + job.row.id));
  }
  build.motions.resize(stored->size());
  for (size_t g = 0; g < stored->size(); ++g) {
    if (!build.motions[g].ParseFromString((*stored)[g])) {
      return fail(DataLossError("corrupt stored result of global window " + std::to_string(g)));
    }
  }
  job.global_build_queued = true;
  global_builds_.push_back(std::move(build));
}

std::vector<GlobalBuild> Scheduler::TakeGlobalBuilds() { return std::exchange(global_builds_, {}); }

}  // namespace lodge::coordinator
