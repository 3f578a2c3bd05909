// Scheduler::Counts (scheduler.h), kept apart from the state machine: it only reads it.
#include "coordinator/scheduler.h"

namespace lodge::coordinator {

SchedulerCounts Scheduler::Counts() const {
  SchedulerCounts c;
  for (const auto& [id, job] : jobs_) {
    const int state = static_cast<int>(job.row.state);
    if (state >= 1 && state <= static_cast<int>(c.jobs.size())) ++c.jobs[state - 1];
    c.windows_done += job.windows.empty() ? job.row.windows_done : job.done;  // ended: the row
    if (job.row.state != StoredJobState::kRunning) continue;
    for (const Window& w : job.windows) {
      if (w.done) continue;
      if (w.running)
        ++c.windows_running;
      else
        ++c.windows_pending;
    }
  }
  return c;
}

}  // namespace lodge::coordinator
