#include "common/nn/ops/intra_op_pool.h"

#include "common/base/check.h"
#include "common/nn/ops/gemm.h"

namespace lodge::nn::ops {

IntraOpPool::IntraOpPool(int threads) {
  LODGE_CHECK(threads >= 1, "IntraOpPool: threads %d < 1", threads);
  next_ = std::vector<PaddedCounter>(static_cast<size_t>(threads));
  workers_.reserve(threads - 1);
  for (int s = 1; s < threads; ++s) workers_.emplace_back([this, s] { WorkerLoop(s); });
}

IntraOpPool::~IntraOpPool() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_.store(true, std::memory_order_release);
  }
  wake_.notify_all();
  for (std::thread& t : workers_) t.join();
}

namespace {
inline void CpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#else
  std::this_thread::yield();
#endif
}

// Spins until ready() or `budget` has passed (the clock read every 64 pauses, ~1 us here);
// returns ready().
template <typename Ready>
bool SpinUntil(std::chrono::microseconds budget, const Ready& ready) {
  using Clock = std::chrono::steady_clock;
  if (ready()) return true;
  const Clock::time_point deadline = Clock::now() + budget;
  for (;;) {
    for (int i = 0; i < 64; ++i) {
      CpuRelax();
      if (ready()) return true;
    }
    if (Clock::now() >= deadline) return ready();
  }
}
}  // namespace

int IntraOpPool::RangeBegin(int slot) const {
  return static_cast<int>(static_cast<int64_t>(num_tasks_) * slot / threads());
}

void IntraOpPool::Drain(int slot) {
  if (per_slot_) {
    fn_(ctx_, slot, slot);
    return;
  }
  const int t = threads();
  for (int k = 0; k < t; ++k) {  // the own range first, then what is left of the others'
    const int victim = (slot + k) % t;
    const int end = RangeBegin(victim + 1);
    std::atomic<int>& next = next_[static_cast<size_t>(victim)].value;
    for (;;) {
      const int task = next.fetch_add(1, std::memory_order_relaxed);
      if (task >= end) break;
      fn_(ctx_, task, slot);
    }
  }
}

void IntraOpPool::RunErased(int num_tasks, Trampoline fn, void* ctx, bool per_slot) {
  per_slot_ = per_slot;
  fn_ = fn;
  ctx_ = ctx;
  num_tasks_ = num_tasks;
  for (int s = 0; s < threads(); ++s) {
    next_[static_cast<size_t>(s)].value.store(RangeBegin(s), std::memory_order_relaxed);
  }
  active_.store(static_cast<int>(workers_.size()), std::memory_order_relaxed);
  {
    std::lock_guard<std::mutex> lock(mu_);
    generation_.fetch_add(1, std::memory_order_release);
  }
  wake_.notify_all();
  Drain(0);
  if (!SpinUntil(kSpin, [this] { return active_.load(std::memory_order_acquire) == 0; })) {
    std::unique_lock<std::mutex> lock(mu_);
    done_.wait(lock, [this] { return active_.load(std::memory_order_acquire) == 0; });
  }
}

void IntraOpPool::WorkerLoop(int slot) {
  PinLibraryThreadsToOne();  // the GEMM library must not start threads of its own here
  long seen = 0;
  auto pending = [&] {
    return stop_.load(std::memory_order_acquire) ||
           generation_.load(std::memory_order_acquire) != seen;
  };
  for (;;) {
    if (!SpinUntil(kSpin, pending)) {
      std::unique_lock<std::mutex> lock(mu_);
      wake_.wait(lock, pending);
    }
    if (stop_.load(std::memory_order_acquire)) return;
    seen = generation_.load(std::memory_order_acquire);
    Drain(slot);
    if (active_.fetch_sub(1, std::memory_order_acq_rel) == 1) {
      std::lock_guard<std::mutex> lock(mu_);  // the caller checks active_ under mu_
      done_.notify_one();
    }
  }
}

}  // namespace lodge::nn::ops
