// NumericsPin: keeps one job's windows on workers with the same numerics fingerprint
// (common/pipeline/numerics.h; proto/README.md, "Numerics").
//
// Workers on other ISAs, precisions or library versions may differ in the last bits, so a job
// whose windows came from two of them would not be byte-identical to a single-process run.
// The first dispatch of a job pins it to that worker's numerics; its other windows go only to
// free workers with the same numerics (a worker that sent none has the distinct numerics "").
// While nothing of the job is computed or running, the pin is released again (the pinned
// worker vanished before delivering anything: nothing would be mixed). If no connected worker
// has the pinned numerics, the job waits; after `wait` its status says so (JobInfo.waiting).
// With allow_mixed (coordinator --allow-mixed-numerics) any worker may take any window.
// Every accepted result's numerics are recorded (JobInfo.window_numerics, the job's JSON).
//
// The pin survives a coordinator restart: the scheduler records each accepted result's
// numerics in the job store (job_numerics, before the result itself) and Restore()s them when
// it resumes the job, so its remaining windows go only to workers with those numerics.
//
// Thread safety: not thread-safe; owned by the scheduler (the coordinator's server thread).
#ifndef LODGE_COORDINATOR_NUMERICS_PIN_H_
#define LODGE_COORDINATOR_NUMERICS_PIN_H_

#include <chrono>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "common/transport/clock.h"
#include "coordinator/worker_registry.h"
#include "lodge/v1/client.pb.h"

namespace lodge::coordinator {

class NumericsPin {
 public:
  // A free worker (model `model_hash`) for the job's next window, or nullptr. `idle`: nothing
  // of the job is computed or running (releases the pin). need_global: a global window (only
  // workers with the global-task capability; the same pin covers the job's segments).
  WorkerEntry* Pick(WorkerRegistry& registry, const std::string& model_hash, bool allow_mixed,
                    bool idle, transport::Clock::TimePoint now, bool need_global = false);
  // A window of the job was dispatched to `worker` (pins the job unless allow_mixed).
  void Dispatched(const WorkerEntry& worker, bool allow_mixed);
  // A result from a worker with `numerics` was accepted.
  void Computed(const std::string& numerics) { computed_.insert(numerics); }
  bool HasComputed(const std::string& numerics) const { return computed_.count(numerics) != 0; }
  // After a restart: the numerics of the results accepted before it (JobStore::LoadNumerics,
  // sorted). A job with any pins to the first (the only one unless mixing was allowed).
  void Restore(const std::vector<std::string>& computed);
  // The numerics of the accepted results, sorted.
  std::vector<std::string> computed() const { return {computed_.begin(), computed_.end()}; }
  // JobInfo.waiting: non-empty once no worker with the pinned numerics was connected for `wait`.
  std::string Waiting(transport::Clock::TimePoint now, std::chrono::milliseconds wait) const;

 private:
  bool pinned_ = false;
  std::string numerics_;
  std::optional<transport::Clock::TimePoint> starved_since_;
  std::set<std::string> computed_;
};

}  // namespace lodge::coordinator

#endif  // LODGE_COORDINATOR_NUMERICS_PIN_H_
