// Scheduler retention (scheduler.h; issue 11 defect 6): `lodge delete`, `lodge prune` and the
// coordinator's --keep-finished policy delete ended jobs -- their store rows, their output
// directory and their record in memory -- and the store is then shrunk a bounded number of
// pages per server-loop turn, so no deletion blocks the coordinator's sockets for long.
#include <algorithm>
#include <filesystem>
#include <system_error>

#include "common/base/logging.h"
#include "common/transport/client.h"
#include "coordinator/scheduler.h"

namespace lodge::coordinator {
namespace {

// Jobs per store transaction: a prune of thousands commits in steps of this many.
constexpr size_t kDeleteBatch = 64;
// Free pages returned to the file system per loop turn (4 KiB pages: 2 MiB, a few ms).
constexpr int kVacuumPagesPerTurn = 512;
// The --keep-finished policy runs at most this often after a job ended, and at least this
// often anyway (a duration limit is reached without any job ending).
constexpr auto kRetentionMinGap = std::chrono::seconds(1);
constexpr auto kRetentionSweep = std::chrono::seconds(10);

// The state as `lodge list` shows it (StoredJobState values are lodge.v1.JobState's).
const char* StateText(StoredJobState s) {
  return transport::JobStateName(static_cast<v1::JobState>(static_cast<int>(s)));
}

}  // namespace

Status Scheduler::DeleteEnded(const std::vector<std::string>& job_ids) {
  auto log = GetLogger("coordinator");
  for (size_t start = 0; start < job_ids.size(); start += kDeleteBatch) {
    const std::vector<std::string> batch(
        job_ids.begin() + static_cast<std::ptrdiff_t>(start),
        job_ids.begin() +
            static_cast<std::ptrdiff_t>(std::min(job_ids.size(), start + kDeleteBatch)));
    LODGE_RETURN_IF_ERROR(store_->DeleteJobs(batch));
    for (const std::string& id : batch) {
      // Job ids are coordinator-made ("j" + 8 hex digits): the path stays inside output_dir.
      std::error_code ec;
      std::filesystem::remove_all(std::filesystem::path(options_.output_dir) / id, ec);
      if (ec) log->warn("job {} deleted, but not its outputs: {}", id, ec.message());
      jobs_.erase(id);
    }
    store_has_free_pages_ = true;
  }
  return OkStatus();
}

Status Scheduler::Delete(const std::string& job_id) {
  auto it = jobs_.find(job_id);
  if (it == jobs_.end()) return NotFoundError("no job " + job_id);
  const Job& job = it->second;
  if (!IsTerminal(job.row.state)) {
    return FailedPreconditionError("job " + job_id + " is " + StateText(job.row.state) +
                                   "; cancel it first (lodge cancel " + job_id + ")");
  }
  if (job.finishing) {
    return FailedPreconditionError("job " + job_id +
                                   " is still writing its outputs; delete it once that ended");
  }
  LODGE_RETURN_IF_ERROR(DeleteEnded({job_id}));
  GetLogger("coordinator")->info("job {} deleted", job_id);
  return OkStatus();
}

StatusOr<std::vector<std::string>> Scheduler::Prune(std::optional<double> older_than_s,
                                                    std::optional<int> keep) {
  if (!older_than_s && !keep) {
    return InvalidArgumentError("prune needs an age (older_than) or a count (keep) limit");
  }
  if ((older_than_s && !(*older_than_s >= 0)) || (keep && *keep < 0)) {
    return InvalidArgumentError("prune limits must not be negative");
  }
  std::vector<const Job*> ended;
  for (const auto& [id, job] : jobs_) {
    if (IsTerminal(job.row.state) && !job.finishing) ended.push_back(&job);
  }
  // Most recently ended first: the first `keep` stay.
  std::sort(ended.begin(), ended.end(), [](const Job* a, const Job* b) {
    return a->row.finished_unix != b->row.finished_unix
               ? a->row.finished_unix > b->row.finished_unix
               : a->row.id > b->row.id;
  });
  const double now = clock_->WallSeconds();
  std::vector<std::string> doomed;
  for (size_t i = keep ? static_cast<size_t>(*keep) : 0; i < ended.size(); ++i) {
    if (older_than_s && now - ended[i]->row.finished_unix < *older_than_s) continue;
    doomed.push_back(ended[i]->row.id);
  }
  std::reverse(doomed.begin(), doomed.end());  // oldest first
  LODGE_RETURN_IF_ERROR(DeleteEnded(doomed));
  if (!doomed.empty()) {
    GetLogger("coordinator")
        ->info("pruned {} ended job(s), {} .. {}", doomed.size(), doomed.front(), doomed.back());
  }
  return doomed;
}

void Scheduler::ApplyRetention() {
  auto log = GetLogger("coordinator");
  const auto now = clock_->Now();
  const bool policy = options_.keep_finished_for || options_.keep_finished_count;
  if (policy && ((job_ended_since_sweep_ && now - last_sweep_ >= kRetentionMinGap) ||
                 now - last_sweep_ >= kRetentionSweep)) {
    last_sweep_ = now;
    job_ended_since_sweep_ = false;
    std::optional<double> older;
    if (options_.keep_finished_for) {
      older = std::chrono::duration<double>(*options_.keep_finished_for).count();
    }
    auto pruned = Prune(older, options_.keep_finished_count);
    if (!pruned.ok()) log->error("--keep-finished: {}", pruned.status().ToString());
  }
  if (store_has_free_pages_) {
    auto left = store_->IncrementalVacuum(kVacuumPagesPerTurn);
    if (!left.ok()) log->error("{}", left.status().ToString());
    store_has_free_pages_ = left.ok() && *left > 0;
  }
}

}  // namespace lodge::coordinator
