#include "coordinator/scheduler.h"

#include <algorithm>
#include <cstdio>
#include <random>

#include "common/base/logging.h"
#include "common/base/utf8.h"
#include "common/motion_export/export.h"
#include "common/transport/client.h"
#include "common/transport/envelope.h"
#include "common/transport/status_convert.h"
#include "common/transport/tensor_convert.h"

namespace lodge::coordinator {
namespace {

constexpr int kMaxGenre = 16;  // spec §2.3: 16 FineDance genres
constexpr size_t kJobIdHexChars = 8;

std::string NewJobId() {
  std::random_device rd;
  std::uniform_int_distribution<uint32_t> dist;
  char buf[16];
  std::snprintf(buf, sizeof buf, "%08x", dist(rd));
  return std::string("j") + std::string(buf, kJobIdHexChars);
}

// A file name from a song name: [A-Za-z0-9._-] kept, anything else '_'.
std::string SafeFileStem(const std::string& song) {
  std::string s = song.empty() ? std::string("song") : song;
  for (char& c : s) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-')) c = '_';
  }
  if (s[0] == '.') s[0] = '_';
  return s;
}

// Worker error codes that no retry can fix: the job fails at once.
bool IsRetryable(StatusCode code) {
  switch (code) {
    case StatusCode::kInvalidArgument:
    case StatusCode::kFailedPrecondition:
    case StatusCode::kOutOfRange:
    case StatusCode::kUnimplemented:
    case StatusCode::kPermissionDenied:
      return false;
    default:
      return true;
  }
}

v1::JobState ToProtoState(StoredJobState s) {
  return static_cast<v1::JobState>(static_cast<int>(s));
}

// The spec without its inline features: what a planned job still needs in memory (its
// exports and options). The store keeps the full spec.
std::string WithoutFeatures(const std::string& spec_bytes) {
  v1::JobSpec spec;
  if (!spec.ParseFromString(spec_bytes) || spec.features_npy().empty()) return spec_bytes;
  spec.clear_features_npy();
  std::string out;
  spec.SerializeToString(&out);
  return out;
}

void LogStoreError(const Status& st) {
  if (!st.ok()) GetLogger("coordinator")->error("{}", st.ToString());
}

}  // namespace

Scheduler::Scheduler(JobStore* store, const JobBackend* backend, const transport::Clock* clock,
                     SchedulerOptions options)
    : store_(store), backend_(backend), clock_(clock), options_(std::move(options)) {}

StatusOr<std::vector<std::string>> Scheduler::Recover() {
  auto log = GetLogger("coordinator");
  LODGE_RETURN_IF_ERROR(
      store_->CloseRunningAttempts("coordinator restarted", clock_->WallSeconds()));
  LODGE_ASSIGN_OR_RETURN(std::vector<JobRow> rows, store_->LoadJobs(/*unfinished_only=*/false));
  std::vector<std::string> to_plan;
  std::vector<std::string> complete, interrupted_plans;
  std::vector<std::pair<std::string, Status>> broken;  // one bad row fails its job only
  for (JobRow& row : rows) {
    Job job;
    job.row = std::move(row);
    if (!job.row.plan.empty()) job.row.spec = WithoutFeatures(job.row.spec);
    const std::string id = job.row.id;
    const int state = static_cast<int>(job.row.state);
    // The numerics of its accepted results: the pin of a resumed job, window_numerics of all.
    if (auto numerics = store_->LoadNumerics(id); numerics.ok()) {
      job.numerics.Restore(*numerics);
    } else {
      broken.emplace_back(id, numerics.status());  // neither planned nor resumed
      jobs_.emplace(id, std::move(job));
      continue;
    }
    if (state < static_cast<int>(StoredJobState::kQueued) ||
        state > static_cast<int>(StoredJobState::kCancelled)) {
      broken.emplace_back(id, DataLossError("job store " + store_->path() + ": job " + id +
                                            " has state " + std::to_string(state)));
      job.row.state = StoredJobState::kQueued;
    } else if (job.row.state == StoredJobState::kQueued) {
      if (job.row.plan_attempts >= options_.max_plan_attempts) {
        interrupted_plans.push_back(id);
      } else {
        to_plan.push_back(id);
      }
    } else if (job.row.state == StoredJobState::kRunning) {
      Status loaded = LoadRunningJob(job);
      if (!loaded.ok()) {
        broken.emplace_back(id, loaded);
        job.windows.clear();
        job.done = 0;
      } else {
        for (size_t i = 0; i < job.windows.size(); ++i) {
          if (!job.windows[i].done) pending_.emplace_back(id, static_cast<int>(i));
        }
        log->info("resuming job {} ({}): {}/{} windows done", id, job.row.song, job.done,
                  job.windows.size());
        if (job.done == static_cast<int>(job.windows.size())) complete.push_back(id);
      }
    }
    jobs_.emplace(id, std::move(job));
  }
  for (const auto& [id, why] : broken) {
    log->error("job {} cannot be resumed: {}", id, why.ToString());
    FailJob(jobs_.at(id), why);
  }
  for (const std::string& id : complete) FinishJob(jobs_.at(id));
  for (const std::string& id : interrupted_plans) {
    Job& job = jobs_.at(id);
    FailJob(job,
            AbortedError("the global stage was started " + std::to_string(job.row.plan_attempts) +
                         " times and never ended (the coordinator stopped during it); "
                         "not started again"));
  }
  return to_plan;
}

Status Scheduler::LoadRunningJob(Job& job) {
  const std::string& id = job.row.id;
  LODGE_ASSIGN_OR_RETURN(std::vector<WindowRow> wins, store_->LoadWindows(id));
  LODGE_ASSIGN_OR_RETURN(std::vector<AttemptRow> attempts, store_->LoadAttempts(id));
  if (wins.empty())
    return DataLossError("job store " + store_->path() + ": job " + id + " has no windows");
  job.windows.resize(wins.size());
  for (const WindowRow& w : wins) {
    if (w.idx < 0 || static_cast<size_t>(w.idx) >= wins.size()) {
      return DataLossError("job store " + store_->path() + ": job " + id + " window index " +
                           std::to_string(w.idx) + " out of range");
    }
    Window& win = job.windows[static_cast<size_t>(w.idx)];
    win.task = w.task;
    win.done = w.done;
    win.attempts = w.attempts;
    if (w.done) ++job.done;
  }
  for (const AttemptRow& a : attempts) {
    if (a.outcome == "failed" || a.outcome == "timeout" || a.outcome == "lost") {
      if (a.idx >= 0 && static_cast<size_t>(a.idx) < job.windows.size()) {
        ++job.windows[static_cast<size_t>(a.idx)].failures;
      }
    }
  }
  return OkStatus();
}

StatusOr<std::string> Scheduler::Submit(const v1::JobSpec& spec) {
  if (spec.features_npy().empty() == spec.features_path().empty()) {
    return InvalidArgumentError("job spec needs exactly one of features_npy / features_path");
  }
  if (spec.genre() < 0 || spec.genre() >= kMaxGenre) {
    return InvalidArgumentError("genre " + std::to_string(spec.genre()) + " is not in [0, 16)");
  }
  for (const std::string& e : spec.exports()) {
    if (!motion::ParseExportFormat(e).ok()) {
      return InvalidArgumentError("job export '" + e + "' is not one of bvh, smplx-npz, joints");
    }
  }
  Job job;
  job.row.id = NewJobId();
  while (jobs_.count(job.row.id) != 0) job.row.id = NewJobId();
  job.row.song = spec.song().empty() ? std::string("song") : spec.song();
  job.row.state = StoredJobState::kQueued;
  job.row.created_unix = clock_->WallSeconds();
  if (!spec.SerializeToString(&job.row.spec))
    return InternalError("could not serialize the job spec");
  LODGE_RETURN_IF_ERROR(store_->CreateJob(job.row));
  const std::string id = job.row.id;
  GetLogger("coordinator")
      ->info("job {} submitted: song '{}'", id, transport::Printable(job.row.song));
  jobs_.emplace(id, std::move(job));
  return id;
}

StatusOr<v1::JobSpec> Scheduler::SpecOf(const std::string& job_id) const {
  auto it = jobs_.find(job_id);
  if (it == jobs_.end()) return NotFoundError("no job " + job_id);
  v1::JobSpec spec;
  if (!spec.ParseFromString(it->second.row.spec)) {
    return DataLossError("job store " + store_->path() + ": job " + job_id + " has a corrupt spec");
  }
  return spec;
}

Status Scheduler::PlanStarted(const std::string& job_id, double now_unix) {
  LODGE_RETURN_IF_ERROR(store_->CountPlanAttempt(job_id, now_unix));
  auto it = jobs_.find(job_id);
  if (it != jobs_.end() && it->second.row.started_unix <= 0) it->second.row.started_unix = now_unix;
  return OkStatus();
}

Scheduler::Job* Scheduler::FindActive(const std::string& job_id) {
  auto it = jobs_.find(job_id);
  if (it == jobs_.end() || IsTerminal(it->second.row.state)) return nullptr;
  return &it->second;
}

void Scheduler::OnPlanned(const std::string& job_id, StatusOr<PlannedJob> planned) {
  Job* job = FindActive(job_id);
  if (job == nullptr || job->row.state != StoredJobState::kQueued) return;  // cancelled meanwhile
  if (!planned.ok()) {
    FailJob(*job, planned.status().WithContext("global stage"));
    return;
  }
  if (planned->tasks.empty()) {
    FailJob(*job, FailedPreconditionError("the global stage produced no windows"));
    return;
  }
  std::vector<std::string> tasks;
  tasks.reserve(planned->tasks.size());
  for (size_t i = 0; i < planned->tasks.size(); ++i) {
    v1::SegmentTask& t = planned->tasks[i];
    t.set_job_id(job_id);
    t.set_window_index(static_cast<int>(i));
    t.set_attempt(0);
    tasks.emplace_back();
    t.SerializeToString(&tasks.back());
  }
  Status st = store_->SavePlan(job_id, planned->plan, tasks);
  if (!st.ok()) {
    FailJob(*job, st);
    return;
  }
  written_this_tick_.insert(job_id);
  job->row.plan = std::move(planned->plan);
  job->row.spec = WithoutFeatures(job->row.spec);  // the features are in the tasks now
  job->row.num_windows = static_cast<int>(tasks.size());
  job->row.state = StoredJobState::kRunning;
  // Fresh windows (a global stage on workers leaves its global windows here).
  job->windows.assign(tasks.size(), Window{});
  job->done = 0;
  job->global_stage = false;
  job->global_build_queued = false;
  for (size_t i = 0; i < tasks.size(); ++i) {
    job->windows[i].task = std::move(tasks[i]);
    pending_.emplace_back(job_id, static_cast<int>(i));
  }
  GetLogger("coordinator")->info("job {}: global stage done, {} windows", job_id, tasks.size());
}

WorkerEntry* Scheduler::PickWorker(Job& job, WorkerRegistry& registry) {
  const bool idle = job.done == 0 && !job.global_computed &&
                    std::none_of(job.windows.begin(), job.windows.end(),
                                 [](const Window& w) { return w.running; });
  return job.numerics.Pick(registry, backend_->model_hash(), options_.allow_mixed_numerics, idle,
                           clock_->Now(), job.global_stage);
}

std::vector<Dispatch> Scheduler::AssignWork(WorkerRegistry& registry) {
  std::vector<Dispatch> out;
  for (auto it = pending_.begin(); it != pending_.end();) {
    const auto [job_id, idx] = *it;
    Job* job = FindActive(job_id);
    if (job == nullptr || job->windows[static_cast<size_t>(idx)].done ||
        job->windows[static_cast<size_t>(idx)].running) {
      it = pending_.erase(it);
      continue;
    }
    WorkerEntry* worker = PickWorker(*job, registry);
    if (worker == nullptr) {
      if (registry.PickFree(backend_->model_hash()) == nullptr) break;  // every worker is busy
      ++it;  // free workers have other numerics than this job's: later jobs may use them
      continue;
    }
    it = pending_.erase(it);
    job->numerics.Dispatched(*worker, options_.allow_mixed_numerics);
    Window& w = job->windows[static_cast<size_t>(idx)];
    w.running = true;
    w.attempt = ++w.attempts;
    w.worker = worker->identity;
    w.started = clock_->Now();
    w.deadline = w.started + options_.segment_deadline;
    deadlines_.insert({w.deadline, job_id, idx});
    registry.AddOutstanding(*worker, KeyOf(*job, idx, w.attempt));
    LogStoreError(store_->StartAttempt(job_id, StoreIdx(*job, idx), w.attempt, worker->name,
                                       clock_->WallSeconds()));
    Dispatch d;
    d.worker_identity = worker->identity;
    if (job->global_stage) {
      d.global.emplace();
      d.global->ParseFromString(w.task);
      d.global->set_attempt(w.attempt);
    } else {
      d.task.ParseFromString(w.task);
      d.task.set_attempt(w.attempt);
    }
    out.push_back(std::move(d));
  }
  return out;
}

void Scheduler::Release(const std::string& job_id, int idx, Window& w) {
  // The worker's busy count drops when its result (or its CANCELLED reply) arrives.
  if (w.running) deadlines_.erase({w.deadline, job_id, idx});
  w.running = false;
  w.worker.clear();
}

Status Scheduler::OnResult(const std::string& identity, WorkerRegistry& registry,
                           const v1::SegmentResult& result) {
  return AcceptResult(identity, registry,
                      {false, result.job_id(), result.window_index(), result.attempt()},
                      result.motion(), result.error(), result.compute_seconds());
}

int Scheduler::StoreIdx(const Job& job, int idx) {
  return job.global_stage ? GlobalAttemptIdx(idx) : idx;
}

std::string Scheduler::KeyOf(const Job& job, int idx, int attempt) {
  return AttemptKey(job.row.id, StoreIdx(job, idx), attempt);
}

void Scheduler::QueueCancel(const Job& job, int idx, const Window& w) {
  v1::SegmentRef ref;
  ref.set_job_id(job.row.id);
  ref.set_window_index(idx);
  ref.set_attempt(w.attempt);
  if (job.global_stage) ref.set_kind(v1::TASK_GLOBAL);
  cancels_.emplace_back(w.worker, std::move(ref));
}

StatusOr<std::vector<float>> Scheduler::ResultValues(const Job& job, int idx,
                                                     const v1::Tensor& motion) const {
  const std::string& bytes = job.windows[static_cast<size_t>(idx)].task;
  std::vector<int64_t> shape;
  if (job.global_stage) {
    v1::GlobalTask task;
    task.ParseFromString(bytes);
    shape = {task.rows(), task.nfeats()};
  } else {
    v1::SegmentTask task;
    task.ParseFromString(bytes);
    shape = {task.frames(), task.nfeats()};
  }
  return transport::TensorFromProto(motion, shape,
                                    std::string(job.global_stage ? "global " : "") +
                                        "result motion of job " + job.row.id + " window " +
                                        std::to_string(idx));
}

Status Scheduler::AcceptResult(const std::string& identity, WorkerRegistry& registry,
                               const ResultRef& ref, const v1::Tensor& motion,
                               const v1::Error& error, double compute_seconds) {
  auto log = GetLogger("coordinator");
  const int idx = ref.idx;
  WorkerEntry* worker = registry.Find(identity);
  const std::string what = std::string(ref.global ? "global task of " : "") + "job " + ref.job_id +
                           " window " + std::to_string(idx) + " attempt " +
                           std::to_string(ref.attempt);
  // Every dispatch is answered by exactly one result (a cancelled one by CANCELLED), which
  // frees that worker's slot; nothing else does. The key names the task kind too.
  const std::string key =
      AttemptKey(ref.job_id, ref.global ? GlobalAttemptIdx(idx) : idx, ref.attempt);
  if (worker == nullptr || idx < 0 || !registry.TakeOutstanding(*worker, key)) {
    return PermissionDeniedError("worker " +
                                 (worker ? worker->name : transport::PeerName(identity)) +
                                 " sent a result for " + what + ", which was not sent to it");
  }
  Job* job = FindActive(ref.job_id);
  if (job == nullptr || job->global_stage != ref.global ||
      static_cast<size_t>(idx) >= job->windows.size()) {
    log->info("dropping result for {}: no such active window", what);
    return OkStatus();
  }
  Window& w = job->windows[static_cast<size_t>(idx)];
  const bool current = w.running && w.worker == identity && w.attempt == ref.attempt;
  if (w.done) return OkStatus();  // a late answer of an abandoned attempt
  const double now_unix = clock_->WallSeconds();
  const Status worker_status = transport::StatusFromProto(error);
  if (!worker_status.ok()) {
    if (!current) return OkStatus();
    Release(job->row.id, idx, w);
    AttemptFailed(*job, idx, "failed", worker_status.WithContext("worker"),
                  IsRetryable(worker_status.code()));
    return OkStatus();
  }
  auto values = ResultValues(*job, idx, motion);
  const bool wrong_shape = !values.ok();
  Status bad = values.ok() ? OkStatus() : values.status();
  if (bad.ok() && !transport::AllFinite(*values)) {
    bad = InternalError("result of " + what + " holds NaN or Inf");
  }
  if (!bad.ok()) {
    log->warn("rejecting result from worker {}: {}", worker->name, bad.ToString());
    if (current) {
      Release(job->row.id, idx, w);
      AttemptFailed(*job, idx, "failed", bad, /*retryable=*/true);
    }
    // A result of another shape than its task's is no computation of that task: a lie.
    if (wrong_shape) {
      return PermissionDeniedError("worker " + worker->name + " sent a malformed result for " +
                                   what + ": " + bad.message());
    }
    return OkStatus();
  }
  std::string bytes;
  motion.SerializeToString(&bytes);
  // The numerics first (once per job and fingerprint), so a restart cannot lose the pin of a
  // window already done (numerics_pin.h).
  Status st = job->numerics.HasComputed(worker->numerics)
                  ? OkStatus()
                  : store_->RecordNumerics(job->row.id, worker->numerics);
  if (st.ok()) {
    st = ref.global
             ? store_->SaveGlobalResult(job->row.id, idx, ref.attempt, bytes, compute_seconds,
                                        now_unix)
             : store_->SaveResult(job->row.id, idx, ref.attempt, bytes, compute_seconds, now_unix);
  }
  if (st.ok()) written_this_tick_.insert(job->row.id);
  if (!st.ok()) {
    log->error("{}", st.ToString());
    if (current) {
      Release(job->row.id, idx, w);
      AttemptFailed(*job, idx, "failed", st, /*retryable=*/true);
    }
    return OkStatus();
  }
  if (w.running && !current) {
    // Another attempt is still out for this window; it is no longer needed.
    QueueCancel(*job, idx, w);
    LogStoreError(store_->EndAttempt(job->row.id, StoreIdx(*job, idx), w.attempt, "cancelled",
                                     "an earlier attempt delivered", now_unix));
  }
  Release(job->row.id, idx, w);
  w.done = true;
  ++job->done;
  ++worker->segments_done;
  if (ref.global) {
    job->global_computed = true;
    job->global_numerics = worker->numerics;
    if (job->done == static_cast<int>(job->windows.size())) QueueGlobalBuild(*job);
    return OkStatus();
  }
  job->compute_seconds_sum += std::chrono::duration<double>(clock_->Now() - w.started).count();
  ++job->compute_count;
  job->numerics.Computed(worker->numerics);
  if (job->done == static_cast<int>(job->windows.size())) FinishJob(*job);
  return OkStatus();
}

void Scheduler::AttemptFailed(Job& job, int idx, const std::string& outcome, const Status& why,
                              bool retryable) {
  Window& w = job.windows[static_cast<size_t>(idx)];
  LogStoreError(store_->EndAttempt(job.row.id, StoreIdx(job, idx), w.attempts, outcome,
                                   why.ToString(), clock_->WallSeconds()));
  ++w.failures;
  if (!retryable || w.failures >= options_.max_attempts) {
    FailJob(job,
            Status(why.code(), "window " + std::to_string(idx) + " failed after " +
                                   std::to_string(w.attempts) + " attempt(s): " + why.message()));
    return;
  }
  GetLogger("coordinator")
      ->warn("job {} window {} attempt {} {}: {}; requeued", job.row.id, idx, w.attempts, outcome,
             why.ToString());
  pending_.emplace_front(job.row.id, idx);  // retried first
}

void Scheduler::OnWorkerLost(const std::string& identity, const std::string& outcome,
                             const std::string& reason) {
  for (auto& [id, job] : jobs_) {
    if (IsTerminal(job.row.state)) continue;
    for (size_t i = 0; i < job.windows.size(); ++i) {
      Window& w = job.windows[i];
      if (!w.running || w.worker != identity) continue;
      Release(id, static_cast<int>(i), w);
      if (outcome == "handed_back" || outcome == "interrupted") {
        // Not the segment's fault (a hand-back, or the coordinator's own restart or stall):
        // requeue without counting a failure (proto/README.md §5.5).
        LogStoreError(store_->EndAttempt(id, StoreIdx(job, static_cast<int>(i)), w.attempts,
                                         outcome, reason, clock_->WallSeconds()));
        pending_.emplace_front(id, static_cast<int>(i));
      } else {
        AttemptFailed(job, static_cast<int>(i), outcome, UnavailableError(reason), true);
      }
      if (IsTerminal(job.row.state)) break;
    }
  }
}

void Scheduler::ExpireDeadlines() {
  const auto now = clock_->Now();
  while (!deadlines_.empty() && std::get<0>(*deadlines_.begin()) <= now) {
    const auto [deadline, id, idx] = *deadlines_.begin();
    Job* job = FindActive(id);
    Window* w = job == nullptr || idx < 0 || static_cast<size_t>(idx) >= job->windows.size()
                    ? nullptr
                    : &job->windows[static_cast<size_t>(idx)];
    if (w == nullptr || !w->running || w->deadline != deadline) {
      deadlines_.erase(deadlines_.begin());  // not running any more (never expected)
      continue;
    }
    QueueCancel(*job, idx, *w);
    Release(id, idx, *w);
    AttemptFailed(*job, idx, "timeout",
                  DeadlineExceededError("no result within " +
                                        std::to_string(options_.segment_deadline.count()) + " ms"),
                  true);
  }
}

StatusOr<v1::JobInfo> Scheduler::Cancel(const std::string& job_id, WorkerRegistry& registry) {
  auto it = jobs_.find(job_id);
  if (it == jobs_.end()) return NotFoundError("no job " + job_id);
  Job& job = it->second;
  if (!IsTerminal(job.row.state)) {
    for (size_t i = 0; i < job.windows.size(); ++i) {
      Window& w = job.windows[i];
      if (!w.running) continue;
      QueueCancel(job, static_cast<int>(i), w);
      LogStoreError(store_->EndAttempt(job_id, StoreIdx(job, static_cast<int>(i)), w.attempt,
                                       "cancelled", "job cancelled", clock_->WallSeconds()));
      Release(job_id, static_cast<int>(i), w);
    }
    EndJob(job, StoredJobState::kCancelled, CancelledError("cancelled by the user"), "");
  }
  return ToInfo(job, registry.TotalCapacity());
}

StatusOr<bool> Scheduler::Retry(const std::string& job_id) {
  auto it = jobs_.find(job_id);
  if (it == jobs_.end()) return NotFoundError("no job " + job_id);
  Job& job = it->second;
  if (job.row.state != StoredJobState::kFailed) {
    // The state as `lodge list` shows it ("SUCCEEDED", not the enum's "JOB_SUCCEEDED").
    const std::string state = transport::JobStateName(ToProtoState(job.row.state));
    return FailedPreconditionError("job " + job_id + " is " + state +
                                   "; only a FAILED job can be retried");
  }
  // An ended job keeps neither its plan nor its features in memory (EndJob): from the store.
  LODGE_ASSIGN_OR_RETURN(JobRow stored, store_->LoadJob(job_id));
  job.windows.clear();
  job.done = 0;
  job.finishing = false;
  job.row.error_code = 0;
  job.row.error_message.clear();
  job.row.finished_unix = 0;
  job.row.plan = std::move(stored.plan);
  job.global_build_queued = false;
  if (job.row.plan.empty()) {
    // A global stage on workers keeps its stored window results, with fresh budgets.
    job.fresh_global_budgets = true;
    job.global_stage = false;
    job.row.spec = std::move(stored.spec);  // with its features again, for the global stage
    job.row.state = StoredJobState::kQueued;
    LODGE_RETURN_IF_ERROR(store_->ResetPlanAttempts(job_id));
    LODGE_RETURN_IF_ERROR(store_->SetJobState(job_id, job.row.state, 0, "", 0, ""));
    GetLogger("coordinator")->info("job {} retried: global stage again", job_id);
    return true;
  }
  LODGE_RETURN_IF_ERROR(LoadRunningJob(job));
  for (Window& w : job.windows) w.failures = 0;
  job.row.state = StoredJobState::kRunning;
  LODGE_RETURN_IF_ERROR(store_->SetJobState(job_id, job.row.state, 0, "", 0, ""));
  for (size_t i = 0; i < job.windows.size(); ++i) {
    if (!job.windows[i].done) pending_.emplace_back(job_id, static_cast<int>(i));
  }
  GetLogger("coordinator")
      ->info("job {} retried: {}/{} windows kept", job_id, job.done, job.windows.size());
  if (job.done == static_cast<int>(job.windows.size())) FinishJob(job);
  return false;
}

void Scheduler::OnStoreCommit(const Status& commit) {
  std::set<std::string> written;
  written.swap(written_this_tick_);
  if (commit.ok()) return;
  for (const std::string& id : written) {
    if (Job* job = FindActive(id)) {
      FailJob(*job, commit.WithContext("saving this job's plan or results"));
    }
  }
}

void Scheduler::FailJob(Job& job, const Status& why) {
  for (size_t i = 0; i < job.windows.size(); ++i) {
    Window& w = job.windows[i];
    if (!w.running) continue;
    QueueCancel(job, static_cast<int>(i), w);
    LogStoreError(store_->EndAttempt(job.row.id, StoreIdx(job, static_cast<int>(i)), w.attempt,
                                     "cancelled", "job failed", clock_->WallSeconds()));
    // The worker's slot is freed when its (dropped) result or its eviction arrives.
    deadlines_.erase({w.deadline, job.row.id, static_cast<int>(i)});
    w.running = false;
  }
  GetLogger("coordinator")->error("job {} failed: {}", job.row.id, why.ToString());
  EndJob(job, StoredJobState::kFailed, why, "");
}

void Scheduler::FinishJob(Job& job) {
  if (job.finishing) return;
  auto fail = [&](const Status& st) { FailJob(job, st.WithContext("stitching")); };
  auto results = store_->LoadResults(job.row.id);
  if (!results.ok()) return fail(results.status());
  if (results->size() != job.windows.size()) {
    return fail(DataLossError("job store has " + std::to_string(results->size()) + " of " +
                              std::to_string(job.windows.size()) + " results"));
  }
  FinishRequest request;
  request.job_id = job.row.id;
  request.plan = job.row.plan;
  request.windows.resize(results->size());
  for (size_t i = 0; i < results->size(); ++i) {
    if (!request.windows[i].ParseFromString((*results)[i])) {
      return fail(DataLossError("corrupt stored result of window " + std::to_string(i)));
    }
  }
  if (!request.spec.ParseFromString(job.row.spec)) {
    return fail(DataLossError("corrupt stored spec of job " + job.row.id));
  }
  request.dir = options_.output_dir + "/" + job.row.id;
  request.stem = SafeFileStem(job.row.song);
  request.window_numerics = job.numerics.computed();
  job.finishing = true;
  finishes_.push_back(std::move(request));
}

std::vector<FinishRequest> Scheduler::TakeFinishes() { return std::exchange(finishes_, {}); }

void Scheduler::OnFinished(const std::string& job_id, const StatusOr<std::string>& output_path) {
  auto it = jobs_.find(job_id);
  if (it == jobs_.end() || !it->second.finishing) return;
  it->second.finishing = false;  // also when cancelled meanwhile: it may be deleted now
  Job* job = FindActive(job_id);
  if (job == nullptr) return;  // cancelled meanwhile
  if (!output_path.ok()) return FailJob(*job, output_path.status());
  GetLogger("coordinator")->info("job {} succeeded: {}", job_id, *output_path);
  EndJob(*job, StoredJobState::kSucceeded, OkStatus(), *output_path);
}

void Scheduler::EndJob(Job& job, StoredJobState state, const Status& why,
                       const std::string& output) {
  job.row.state = state;
  job.row.error_code = static_cast<int>(why.code());
  job.row.error_message = why.message();
  job.row.finished_unix = clock_->WallSeconds();
  job.row.output_path = output;
  LogStoreError(store_->SetJobState(job.row.id, state, job.row.error_code, job.row.error_message,
                                    job.row.finished_unix, output));
  // Issue 11 defect 6: an ended job keeps only its record -- its counts move into the row
  // (as for a job loaded ended after a restart) and its windows (tasks with their constraints),
  // plan and inline features are dropped; `lodge retry` reloads what it needs from the store.
  if (!job.windows.empty()) {
    int retries = 0;
    for (const Window& w : job.windows) retries += std::max(0, w.attempts - 1);
    job.row.num_windows = static_cast<int>(job.windows.size());
    job.row.windows_done = job.done;
    job.row.retries = retries;
  }
  std::vector<Window>().swap(job.windows);
  job.done = 0;
  std::string().swap(job.row.plan);
  job.row.spec = WithoutFeatures(job.row.spec);
  job.row.spec.shrink_to_fit();
  job_ended_since_sweep_ = true;
}

v1::JobInfo Scheduler::ToInfo(const Job& job, int total_capacity) const {
  v1::JobInfo info;
  info.set_job_id(job.row.id);
  info.set_song(job.row.song);
  info.set_state(ToProtoState(job.row.state));
  // Windows are in memory for jobs planned or resumed by this process; for the others (ended
  // before a restart) the counts come from the store.
  const bool loaded = !job.windows.empty() && !job.global_stage;
  info.set_windows_total(loaded ? static_cast<int>(job.windows.size()) : job.row.num_windows);
  info.set_windows_done(loaded ? job.done : job.row.windows_done);
  int retries = 0;
  for (const Window& w : job.windows) retries += std::max(0, w.attempts - 1);
  info.set_retries(loaded ? retries : job.row.retries);
  info.set_created_unix(job.row.created_unix);
  if (job.row.started_unix > 0) info.set_started_unix(job.row.started_unix);
  info.set_finished_unix(job.row.finished_unix);
  double eta = -1;
  if (job.row.state == StoredJobState::kRunning && job.compute_count > 0 && total_capacity > 0) {
    const double per_window = job.compute_seconds_sum / job.compute_count;
    const int remaining = static_cast<int>(job.windows.size()) - job.done;
    eta = per_window * static_cast<double>((remaining + total_capacity - 1) / total_capacity);
  }
  info.set_eta_seconds(eta);
  if (job.row.error_code != 0) {
    info.mutable_error()->set_code(static_cast<v1::ErrorCode>(job.row.error_code));
    info.mutable_error()->set_message(ToValidUtf8(job.row.error_message));
  }
  info.set_output_path(job.row.output_path);
  for (const std::string& n : job.numerics.computed()) info.add_window_numerics(n);
  info.set_global_numerics(job.global_numerics ? *job.global_numerics : backend_->numerics());
  if (!IsTerminal(job.row.state)) {
    info.set_waiting(job.numerics.Waiting(clock_->Now(), options_.numerics_wait));
  }
  return info;
}

StatusOr<v1::JobInfo> Scheduler::Info(const std::string& job_id, int total_capacity) const {
  auto it = jobs_.find(job_id);
  if (it == jobs_.end()) return NotFoundError("no job " + job_id);
  return ToInfo(it->second, total_capacity);
}

std::vector<v1::JobInfo> Scheduler::List(int total_capacity) const {
  bool more = false;
  return ListPage(total_capacity, std::nullopt, jobs_.size(), &more);
}

std::vector<v1::JobInfo> Scheduler::ListPage(int total_capacity,
                                             const std::optional<ListKey>& after, size_t limit,
                                             bool* more) const {
  const auto before = [](double ca, const std::string& ia, double cb, const std::string& ib) {
    return ca != cb ? ca < cb : ia < ib;
  };
  std::vector<const Job*> jobs;
  for (const auto& [id, job] : jobs_) {
    if (after && !before(after->created_unix, after->id, job.row.created_unix, job.row.id))
      continue;
    jobs.push_back(&job);
  }
  const auto order = [&](const Job* a, const Job* b) {
    return before(a->row.created_unix, a->row.id, b->row.created_unix, b->row.id);
  };
  *more = jobs.size() > limit;
  if (*more) {
    std::nth_element(jobs.begin(), jobs.begin() + static_cast<std::ptrdiff_t>(limit), jobs.end(),
                     order);
    jobs.resize(limit);
  }
  std::sort(jobs.begin(), jobs.end(), order);
  std::vector<v1::JobInfo> out;
  out.reserve(jobs.size());
  for (const Job* j : jobs) out.push_back(ToInfo(*j, total_capacity));
  return out;
}

StatusOr<std::string> Scheduler::OutputPath(const std::string& job_id) const {
  auto it = jobs_.find(job_id);
  if (it == jobs_.end()) return NotFoundError("no job " + job_id);
  const JobRow& row = it->second.row;
  if (row.state != StoredJobState::kSucceeded) {
    return FailedPreconditionError("job " + job_id + " has not succeeded (state " +
                                   v1::JobState_Name(ToProtoState(row.state)) + ")");
  }
  return row.output_path;
}

std::vector<std::pair<std::string, v1::SegmentRef>> Scheduler::TakeCancels() {
  return std::exchange(cancels_, {});
}

transport::Clock::TimePoint Scheduler::NextDeadline() const {
  return deadlines_.empty() ? transport::Clock::TimePoint::max() : std::get<0>(*deadlines_.begin());
}

}  // namespace lodge::coordinator
