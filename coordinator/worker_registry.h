// WorkerRegistry: the coordinator's view of connected workers (Paranoid Pirate liveness).
//
// A worker is registered by READY (after the coordinator checked its protocol version and
// model hash), refreshed by any message from it, and presumed dead once it has been silent for
// heartbeat_interval * liveness; Expired() returns those, and the coordinator evicts them and
// requeues their segments. Busy counts track capacity: a worker gets a segment only while
// busy < capacity.
//
// Thread safety: not thread-safe; owned by the coordinator's server thread.
#ifndef LODGE_COORDINATOR_WORKER_REGISTRY_H_
#define LODGE_COORDINATOR_WORKER_REGISTRY_H_

#include <chrono>
#include <map>
#include <string>
#include <vector>

#include "common/transport/clock.h"

namespace lodge::coordinator {

struct WorkerEntry {
  std::string identity;  // ROUTER routing id
  std::string name;      // from READY (host:pid)
  std::string model_hash;
  std::string numerics;  // READY's canonical numerics fingerprint; "" = the worker sent none
  int capacity = 1;
  int threads = 1;
  int busy = 0;
  int segments_done = 0;
  transport::Clock::TimePoint last_seen;
  transport::Clock::TimePoint last_sent;
};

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
  // A worker with free capacity and the given model hash (and numerics, if given), least busy
  // first; nullptr if none.
  WorkerEntry* PickFree(const std::string& model_hash, const std::string* numerics = nullptr);
  // Whether any worker (busy or not) has this model hash and numerics.
  bool Has(const std::string& model_hash, const std::string& numerics) const;
  int TotalCapacity() const;
  const std::map<std::string, WorkerEntry>& workers() const { return workers_; }

 private:
  const transport::Clock* clock_;
  std::chrono::milliseconds interval_;
  int liveness_;
  std::map<std::string, WorkerEntry> workers_;
};

}  // namespace lodge::coordinator

#endif  // LODGE_COORDINATOR_WORKER_REGISTRY_H_
