#include "coordinator/worker_registry.h"

namespace lodge::coordinator {

std::string AttemptKey(const std::string& job_id, int window_index, int attempt) {
  return job_id + "/" + std::to_string(window_index) + "/" + std::to_string(attempt);
}

void WorkerRegistry::AddOutstanding(WorkerEntry& worker, const std::string& key) {
  worker.outstanding.insert(key);
  worker.busy = static_cast<int>(worker.outstanding.size());
}

bool WorkerRegistry::TakeOutstanding(WorkerEntry& worker, const std::string& key) {
  const bool was = worker.outstanding.erase(key) == 1;
  worker.busy = static_cast<int>(worker.outstanding.size());
  return was;
}

void WorkerRegistry::Add(WorkerEntry entry) {
  entry.last_seen = entry.last_sent = clock_->Now();
  const std::string id = entry.identity;
  workers_[id] = std::move(entry);
}

void WorkerRegistry::Remove(const std::string& identity) { workers_.erase(identity); }

WorkerEntry* WorkerRegistry::Find(const std::string& identity) {
  auto it = workers_.find(identity);
  return it == workers_.end() ? nullptr : &it->second;
}

void WorkerRegistry::Touch(const std::string& identity) {
  if (auto* w = Find(identity)) w->last_seen = clock_->Now();
}

std::vector<std::string> WorkerRegistry::Expired() const {
  const auto now = clock_->Now();
  std::vector<std::string> out;
  for (const auto& [id, w] : workers_) {
    if (now - w.last_seen > interval_ * liveness_) out.push_back(id);
  }
  return out;
}

std::vector<std::string> WorkerRegistry::DueForHeartbeat() const {
  const auto now = clock_->Now();
  std::vector<std::string> out;
  for (const auto& [id, w] : workers_) {
    if (now - w.last_sent >= interval_) out.push_back(id);
  }
  return out;
}

void WorkerRegistry::MarkSent(const std::string& identity) {
  if (auto* w = Find(identity)) w->last_sent = clock_->Now();
}

WorkerEntry* WorkerRegistry::PickFree(const std::string& model_hash, const std::string* numerics,
                                      bool need_global) {
  WorkerEntry* best = nullptr;
  for (auto& [id, w] : workers_) {
    if (w.model_hash != model_hash || w.busy >= w.capacity) continue;
    if (need_global && !w.global_tasks) continue;
    if (numerics != nullptr && w.numerics != *numerics) continue;
    // Least loaded (fraction of capacity), ties by identity order: spreads segments.
    if (best == nullptr || w.busy * best->capacity < best->busy * w.capacity) best = &w;
  }
  return best;
}

bool WorkerRegistry::Has(const std::string& model_hash, const std::string& numerics,
                         bool need_global) const {
  for (const auto& [id, w] : workers_) {
    if (need_global && !w.global_tasks) continue;
    if (w.model_hash == model_hash && w.numerics == numerics) return true;
  }
  return false;
}

int WorkerRegistry::TotalCapacity() const {
  int n = 0;
  for (const auto& [id, w] : workers_) n += w.capacity;
  return n;
}

}  // namespace lodge::coordinator
