#include "common/nn/ops/intra_op_pool.h"

#include "common/base/check.h"
#include "common/nn/ops/gemm.h"

namespace lodge::nn::ops {

IntraOpPool::IntraOpPool(int threads) {
  LODGE_CHECK(threads >= 1, "IntraOpPool: threads %d < 1", threads);
  workers_.reserve(threads - 1);
  for (int s = 1; s < threads; ++s) workers_.emplace_back([this, s] { WorkerLoop(s); });
}

IntraOpPool::~IntraOpPool() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  wake_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void IntraOpPool::Drain(int slot) {
  for (;;) {
    const int task = next_.fetch_add(1, std::memory_order_relaxed);
    if (task >= num_tasks_) return;
    fn_(ctx_, task, slot);
  }
}

void IntraOpPool::RunErased(int num_tasks, Trampoline fn, void* ctx) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    fn_ = fn;
    ctx_ = ctx;
    num_tasks_ = num_tasks;
    next_.store(0, std::memory_order_relaxed);
    active_ = static_cast<int>(workers_.size());
    ++generation_;
  }
  wake_.notify_all();
  Drain(0);
  std::unique_lock<std::mutex> lock(mu_);
  done_.wait(lock, [this] { return active_ == 0; });
}

void IntraOpPool::WorkerLoop(int slot) {
  PinLibraryThreadsToOne();  // the GEMM library must not start threads of its own here
  long seen = 0;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mu_);
      wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
    }
    Drain(slot);
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (--active_ == 0) done_.notify_one();
    }
  }
}

}  // namespace lodge::nn::ops
