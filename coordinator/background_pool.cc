#include "coordinator/background_pool.h"

#include <algorithm>
#include <exception>
#include <optional>
#include <utility>

#include "common/base/logging.h"

namespace lodge::coordinator {

BackgroundPool::BackgroundPool(zmq::context_t& context, int threads, std::string notify_endpoint)
    : context_(context), notify_endpoint_(std::move(notify_endpoint)) {
  for (int i = 0; i < std::max(1, threads); ++i) threads_.emplace_back([this] { Run(); });
}

BackgroundPool::~BackgroundPool() {
  queue_.Close();
  for (auto& t : threads_) t.join();
}

void BackgroundPool::Post(Task task) { queue_.Push(std::move(task)); }

void BackgroundPool::RunCompletions() {
  std::vector<Completion> done;
  {
    std::lock_guard<std::mutex> lock(mu_);
    done = std::exchange(done_, {});
  }
  for (Completion& c : done) c();
}

void BackgroundPool::Run() {
  zmq::socket_t notify(context_, zmq::socket_type::push);
  notify.set(zmq::sockopt::linger, 0);
  notify.connect(notify_endpoint_);
  for (;;) {
    std::optional<Task> task = queue_.Pop();
    if (!task) return;
    Completion completion;
    try {
      completion = (*task)();
    } catch (const std::exception& e) {
      // Tasks catch their own exceptions (they know the job); this is the last line of defence,
      // so that nothing escapes the thread (std::terminate would abort the coordinator).
      GetLogger("coordinator")->error("background task failed: {}", e.what());
    } catch (...) {
      GetLogger("coordinator")->error("background task failed with a non-standard exception");
    }
    if (!completion) continue;
    {
      std::lock_guard<std::mutex> lock(mu_);
      done_.push_back(std::move(completion));
    }
    try {
      notify.send(zmq::str_buffer("p"), zmq::send_flags::dontwait);
    } catch (const zmq::error_t&) {
      return;  // context terminating: the coordinator is shutting down
    }
  }
}

}  // namespace lodge::coordinator
