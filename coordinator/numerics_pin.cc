#include "coordinator/numerics_pin.h"

#include "common/pipeline/numerics.h"

namespace lodge::coordinator {

WorkerEntry* NumericsPin::Pick(WorkerRegistry& registry, const std::string& model_hash,
                               bool allow_mixed, bool idle, transport::Clock::TimePoint now,
                               bool need_global) {
  if (pinned_ && idle) {
    pinned_ = false;
    starved_since_.reset();
  }
  if (allow_mixed || !pinned_) return registry.PickFree(model_hash, nullptr, need_global);
  WorkerEntry* worker = registry.PickFree(model_hash, &numerics_, need_global);
  if (worker != nullptr || registry.Has(model_hash, numerics_, need_global)) {
    starved_since_.reset();  // a matching worker exists (perhaps busy): not starving
  } else if (!starved_since_) {
    starved_since_ = now;
  }
  return worker;
}

void NumericsPin::Dispatched(const WorkerEntry& worker, bool allow_mixed) {
  if (allow_mixed || pinned_) return;
  pinned_ = true;
  numerics_ = worker.numerics;
  starved_since_.reset();
}

void NumericsPin::Restore(const std::vector<std::string>& computed) {
  computed_.insert(computed.begin(), computed.end());
  if (computed.empty()) return;
  pinned_ = true;
  numerics_ = computed.front();
  starved_since_.reset();
}

std::string NumericsPin::Waiting(transport::Clock::TimePoint now,
                                 std::chrono::milliseconds wait) const {
  if (!pinned_ || !starved_since_ || now - *starved_since_ < wait) return {};
  const auto seconds = std::chrono::duration_cast<std::chrono::seconds>(now - *starved_since_);
  return "no connected worker has numerics " + pipeline::NumericsFingerprint(numerics_) + " (" +
         (numerics_.empty() ? std::string("a worker that reports none") : numerics_) +
         "), which computed this job's windows so far, for " + std::to_string(seconds.count()) +
         " s: start one, or restart the coordinator with --allow-mixed-numerics";
}

}  // namespace lodge::coordinator
