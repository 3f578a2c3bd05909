// PlannerPool: the coordinator's thread pool for the global stage (JobBackend::Plan, the
// expensive global diffusion), so the server thread keeps serving heartbeats and clients while a
// song is planned. Each pool thread owns one inproc PUSH socket connected to `notify_endpoint`
// and sends a one-byte wake-up there after it queued a finished plan; the server thread (which
// owns the PULL end) then collects the plans with TakeDone().
//
// Thread safety: Post() and TakeDone() may be called from any thread.
#ifndef LODGE_COORDINATOR_PLANNER_POOL_H_
#define LODGE_COORDINATOR_PLANNER_POOL_H_

#include <condition_variable>
#include <deque>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>
#include <zmq.hpp>

#include "coordinator/job_backend.h"

namespace lodge::coordinator {

class PlannerPool {
 public:
  PlannerPool(zmq::context_t& context, const JobBackend* backend, int threads,
              std::string notify_endpoint);
  ~PlannerPool();  // finishes the plan in progress on each thread, drops queued ones
  PlannerPool(const PlannerPool&) = delete;
  PlannerPool& operator=(const PlannerPool&) = delete;

  void Post(std::string job_id, v1::JobSpec spec);
  std::vector<std::pair<std::string, StatusOr<PlannedJob>>> TakeDone();

 private:
  void Run();

  zmq::context_t& context_;
  const JobBackend* backend_;
  const std::string notify_endpoint_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;                                            // guarded by mu_
  std::deque<std::pair<std::string, v1::JobSpec>> queue_;        // guarded by mu_
  std::vector<std::pair<std::string, StatusOr<PlannedJob>>> done_;  // guarded by mu_
  std::vector<std::thread> threads_;
};

}  // namespace lodge::coordinator

#endif  // LODGE_COORDINATOR_PLANNER_POOL_H_
