#include "coordinator/planner_pool.h"

#include "common/base/logging.h"

namespace lodge::coordinator {

PlannerPool::PlannerPool(zmq::context_t& context, const JobBackend* backend, int threads,
                         std::string notify_endpoint)
    : context_(context), backend_(backend), notify_endpoint_(std::move(notify_endpoint)) {
  for (int i = 0; i < std::max(1, threads); ++i) threads_.emplace_back([this] { Run(); });
}

PlannerPool::~PlannerPool() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  for (auto& t : threads_) t.join();
}

void PlannerPool::Post(std::string job_id, v1::JobSpec spec) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    queue_.emplace_back(std::move(job_id), std::move(spec));
  }
  cv_.notify_one();
}

std::vector<std::pair<std::string, StatusOr<PlannedJob>>> PlannerPool::TakeDone() {
  std::lock_guard<std::mutex> lock(mu_);
  return std::exchange(done_, {});
}

void PlannerPool::Run() {
  zmq::socket_t notify(context_, zmq::socket_type::push);
  notify.set(zmq::sockopt::linger, 0);
  notify.connect(notify_endpoint_);
  for (;;) {
    std::pair<std::string, v1::JobSpec> item;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] { return stop_ || !queue_.empty(); });
      if (stop_) return;
      item = std::move(queue_.front());
      queue_.pop_front();
    }
    GetLogger("coordinator")->info("job {}: global stage started", item.first);
    StatusOr<PlannedJob> planned = backend_->Plan(item.second);
    {
      std::lock_guard<std::mutex> lock(mu_);
      done_.emplace_back(item.first, std::move(planned));
    }
    try {
      notify.send(zmq::str_buffer("p"), zmq::send_flags::dontwait);
    } catch (const zmq::error_t&) {
      // Context terminating: the coordinator is shutting down.
      return;
    }
  }
}

}  // namespace lodge::coordinator
