// WorkerRegistry: the coordinator's view of connected workers (Paranoid Pirate liveness).
//
// A worker is registered by READY (after the coordinator checked its protocol version and
// model hash), refreshed by any message from it, and presumed dead once it has been silent for
// heartbeat_interval * liveness; Expired() returns those, and the coordinator evicts them and
// requeues their segments. Capacity is counted per attempt: every segment sent to a worker is
// recorded as outstanding on it until that worker answers that very (job, window, attempt), so
// a worker gets a segment only while it has fewer than `capacity` outstanding, and an answer
// for an attempt it was never sent (a forged or repeated result) frees nothing.
//
// Cost (bench/cluster_sim, 2,000 workers): every query the server loop makes each turn is
// O(log N) or O(answer), not O(N): free workers are kept ordered by load, and every worker by
// last_seen and by last_sent, so Touch / MarkSent / a busy change re-file one entry.
//
// Thread safety: not thread-safe; owned by the coordinator's server thread.
#ifndef LODGE_COORDINATOR_WORKER_REGISTRY_H_
#define LODGE_COORDINATOR_WORKER_REGISTRY_H_

#include <chrono>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "common/transport/clock.h"

namespace lodge::coordinator {

struct WorkerEntry {
  std::string identity;  // ROUTER routing id
  std::string name;      // from READY (host:pid)
  std::string model_hash;
  std::string numerics;  // READY's canonical numerics fingerprint; "" = the worker sent none
  std::string address;   // the peer's address as seen here (WorkerInfo.address); "" unknown
  int capacity = 1;
  int threads = 1;
  bool global_tasks = false;          // READY listed "global-task" (proto/README.md §5.7)
  int busy = 0;                       // outstanding.size()
  std::set<std::string> outstanding;  // AttemptKey()s sent to it and not answered yet
  int segments_done = 0;
  transport::Clock::TimePoint last_seen;
  transport::Clock::TimePoint last_sent;
};

// The key of one dispatched attempt.
std::string AttemptKey(const std::string& job_id, int window_index, int attempt);

class WorkerRegistry {
 public:
  WorkerRegistry(const transport::Clock* clock, std::chrono::milliseconds heartbeat_interval,
                 int liveness)
      : clock_(clock), interval_(heartbeat_interval), liveness_(liveness) {}

  // Registers (or re-registers) `entry.identity`; last_seen = now.
  void Add(WorkerEntry entry);
  void Remove(const std::string& identity);
  WorkerEntry* Find(const std::string& identity);
  // Any message from the worker counts as a sign of life.
  void Touch(const std::string& identity);
  // Workers silent for longer than interval * liveness.
  std::vector<std::string> Expired() const;
  // Workers to which nothing was sent for an interval (they get a HEARTBEAT).
  std::vector<std::string> DueForHeartbeat() const;
  void MarkSent(const std::string& identity);
  // A worker with free capacity and the given model hash (and numerics, if given; and the
  // global-task capability, if need_global), least busy first; nullptr if none.
  WorkerEntry* PickFree(const std::string& model_hash, const std::string* numerics = nullptr,
                        bool need_global = false);
  // Whether any worker (busy or not) has this model hash and numerics (and the capability).
  bool Has(const std::string& model_hash, const std::string& numerics,
           bool need_global = false) const;
  // Records a segment sent to the worker (a registered entry of this registry).
  void AddOutstanding(WorkerEntry& worker, const std::string& key);
  // The worker answered attempt `key`: true if it was outstanding on it (and frees its slot).
  bool TakeOutstanding(WorkerEntry& worker, const std::string& key);
  int TotalCapacity() const { return total_capacity_; }
  const std::map<std::string, WorkerEntry>& workers() const { return workers_; }

 private:
  // Free workers, least loaded (busy / capacity) first, ties by identity: PickFree's order.
  struct ByLoad {
    bool operator()(const WorkerEntry* a, const WorkerEntry* b) const;
  };
  using TimeIndex = std::set<std::pair<transport::Clock::TimePoint, const WorkerEntry*>>;
  void Unindex(const WorkerEntry& w);
  void Index(const WorkerEntry& w);

  const transport::Clock* clock_;
  std::chrono::milliseconds interval_;
  int liveness_;
  std::map<std::string, WorkerEntry> workers_;  // nodes are stable: the indexes point in
  std::set<const WorkerEntry*, ByLoad> free_;
  TimeIndex by_seen_, by_sent_;
  std::map<std::pair<std::string, std::string>, int> count_;  // (model hash, numerics) -> workers
  int total_capacity_ = 0;
};

}  // namespace lodge::coordinator

#endif  // LODGE_COORDINATOR_WORKER_REGISTRY_H_
