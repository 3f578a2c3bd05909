#include "coordinator/worker_registry.h"

#include <algorithm>

namespace lodge::coordinator {

std::string AttemptKey(const std::string& job_id, int window_index, int attempt) {
  return job_id + "/" + std::to_string(window_index) + "/" + std::to_string(attempt);
}

bool WorkerRegistry::ByLoad::operator()(const WorkerEntry* a, const WorkerEntry* b) const {
  const int64_t la = int64_t{a->busy} * b->capacity, lb = int64_t{b->busy} * a->capacity;
  return la != lb ? la < lb : a->identity < b->identity;
}

void WorkerRegistry::Unindex(const WorkerEntry& w) {
  free_.erase(&w);
  by_seen_.erase({w.last_seen, &w});
  by_sent_.erase({w.last_sent, &w});
}

void WorkerRegistry::Index(const WorkerEntry& w) {
  if (w.busy < w.capacity) free_.insert(&w);
  by_seen_.insert({w.last_seen, &w});
  by_sent_.insert({w.last_sent, &w});
}

void WorkerRegistry::AddOutstanding(WorkerEntry& worker, const std::string& key) {
  free_.erase(&worker);
  worker.outstanding.insert(key);
  worker.busy = static_cast<int>(worker.outstanding.size());
  if (worker.busy < worker.capacity) free_.insert(&worker);
}

bool WorkerRegistry::TakeOutstanding(WorkerEntry& worker, const std::string& key) {
  free_.erase(&worker);
  const bool was = worker.outstanding.erase(key) == 1;
  worker.busy = static_cast<int>(worker.outstanding.size());
  if (worker.busy < worker.capacity) free_.insert(&worker);
  return was;
}

void WorkerRegistry::Add(WorkerEntry entry) {
  entry.last_seen = entry.last_sent = clock_->Now();
  entry.busy = static_cast<int>(entry.outstanding.size());
  Remove(entry.identity);
  const std::string id = entry.identity;
  const WorkerEntry& w = workers_.emplace(id, std::move(entry)).first->second;
  total_capacity_ += w.capacity;
  ++count_[{w.model_hash, w.numerics}];
  Index(w);
}

void WorkerRegistry::Remove(const std::string& identity) {
  auto it = workers_.find(identity);
  if (it == workers_.end()) return;
  Unindex(it->second);
  total_capacity_ -= it->second.capacity;
  auto c = count_.find({it->second.model_hash, it->second.numerics});
  if (c != count_.end() && --c->second == 0) count_.erase(c);
  workers_.erase(it);
}

WorkerEntry* WorkerRegistry::Find(const std::string& identity) {
  auto it = workers_.find(identity);
  return it == workers_.end() ? nullptr : &it->second;
}

void WorkerRegistry::Touch(const std::string& identity) {
  WorkerEntry* w = Find(identity);
  if (w == nullptr) return;
  by_seen_.erase({w->last_seen, w});
  w->last_seen = clock_->Now();
  by_seen_.insert({w->last_seen, w});
}

namespace {
// The identities of the index's entries older than `cutoff` (strictly older when `strict`), in
// identity order (as a scan of the map would list them).
template <typename Index>
std::vector<std::string> OlderThan(const Index& index, transport::Clock::TimePoint cutoff,
                                   bool strict) {
  std::vector<std::string> out;
  for (const auto& [t, w] : index) {
    if (strict ? !(t < cutoff) : t > cutoff) break;
    out.push_back(w->identity);
  }
  std::sort(out.begin(), out.end());
  return out;
}
}  // namespace

std::vector<std::string> WorkerRegistry::Expired() const {
  // now - last_seen > interval * liveness
  return OlderThan(by_seen_, clock_->Now() - interval_ * liveness_, /*strict=*/true);
}

std::vector<std::string> WorkerRegistry::DueForHeartbeat() const {
  // now - last_sent >= interval
  return OlderThan(by_sent_, clock_->Now() - interval_, /*strict=*/false);
}

void WorkerRegistry::MarkSent(const std::string& identity) {
  WorkerEntry* w = Find(identity);
  if (w == nullptr) return;
  by_sent_.erase({w->last_sent, w});
  w->last_sent = clock_->Now();
  by_sent_.insert({w->last_sent, w});
}

WorkerEntry* WorkerRegistry::PickFree(const std::string& model_hash, const std::string* numerics,
                                      bool need_global) {
  // free_ is in PickFree's order; a worker of another model or numerics (or without the
  // global-task capability, when that is needed) is skipped (one model and one fingerprint per
  // cluster is the common case: the first entry is the answer).
  for (const WorkerEntry* w : free_) {
    if (w->model_hash != model_hash) continue;
    if (need_global && !w->global_tasks) continue;
    if (numerics != nullptr && w->numerics != *numerics) continue;
    return const_cast<WorkerEntry*>(w);
  }
  return nullptr;
}

bool WorkerRegistry::Has(const std::string& model_hash, const std::string& numerics,
                         bool need_global) const {
  if (!need_global) return count_.count({model_hash, numerics}) != 0;
  // Global tasks only (one check per queued global window): a scan.
  for (const auto& [id, w] : workers_) {
    if (w.global_tasks && w.model_hash == model_hash && w.numerics == numerics) return true;
  }
  return false;
}

}  // namespace lodge::coordinator
