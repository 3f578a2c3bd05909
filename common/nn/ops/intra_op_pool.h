// IntraOpPool: the threads that share one window's work (GEMM tiles, attention heads, row
// blocks). The caller of Run is slot 0; slots 1..threads-1 are persistent threads owned by the
// pool, so a pass starts no thread and allocates nothing.
//
//   pool.Run(num_tasks, fn): calls fn(task, slot) for every task in [0, num_tasks) and returns
//   when all are done; slot in [0, threads()) names the thread, so fn may use per-slot buffers.
//
// Determinism contract: callers split work into tasks whose boundaries depend only on the
// shapes, never on threads(); every output element is computed by one task in a fixed order,
// so results are bit-identical for any thread count (tests/nn: ThreadCountInvariance).
// fn must not throw. Run is not re-entrant (one window, one pool); the pool is not shared
// between windows. std::function is avoided so that Run never allocates.
//
// Which slot runs a task: slot s owns the contiguous range [num_tasks * s / threads,
// num_tasks * (s + 1) / threads) and runs it first, in order; a slot done with its own range
// takes what is left of the others' (one atomic counter per range). So a row-block op and the
// next one over the same rows put row r on the same slot when both are balanced, and its
// data stays in that core's cache (the FiLM residual, LayerNorm and rotary of 16-row blocks,
// the Dense of 64-row blocks after them). Measured against one shared counter (tasks in
// order to whichever slot asks first), full-size bf16 local pass, 2 threads, dev VM:
// 27.3 -> 25.8 ms wall and 53.1 -> 50.4 ms CPU per pass; with two busy loops beside it, the
// same within the noise (50-57 vs 51-67 ms wall).
//
// Hand-off: a pass runs ~150 Runs (GEMMs, attention, row-wise ops), so the barrier is on the
// hot path. Idle workers and the waiting caller first spin on atomics for up to kSpin, then
// block on a condition variable. The bound is time, not a pause count (a pause takes 18 ns on
// the Zen 5 dev VM and ~40 ns on Skylake), and about what a block costs there: a futex wake
// and a context switch, ~8 us of wall time each. Measured on the dev VM, full-size bf16 local
// pass, 2 threads (ms wall / ms CPU per pass, process; spin in pauses):
//   quiet:        256 (4.6 us) 28.6 / 54.1, 1024 (18 us) 27.2 / 52.7, 4096 (73 us) 27.0 / 53.2
//                 (256: ~500 futex calls and ~150 context switches per pass; 4096: ~20 and ~4)
//   2 busy loops: 256 51-61 / 47-51, 1024 53-72 / 49-53, 4096 60 / 56-59
// so a long (OpenMP-style) spin helps a dedicated node a little and costs an oversubscribed
// one more; 20 us takes most of the first and little of the second.
#ifndef LODGE_COMMON_NN_OPS_INTRA_OP_POOL_H_
#define LODGE_COMMON_NN_OPS_INTRA_OP_POOL_H_

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>
#include <type_traits>
#include <vector>

namespace lodge::nn::ops {

class IntraOpPool {
 public:
  // threads >= 1 (1: no extra thread, Run calls fn inline).
  explicit IntraOpPool(int threads);
  IntraOpPool(const IntraOpPool&) = delete;
  IntraOpPool& operator=(const IntraOpPool&) = delete;
  ~IntraOpPool();

  int threads() const { return static_cast<int>(workers_.size()) + 1; }

  // Rows [0, rows) cut into blocks of `block` rows (the last one shorter): fn(r0, r1, slot)
  // once per block [r0, r1). The blocks depend only on rows and block (determinism contract).
  template <typename Fn>
  void ForRowBlocks(int64_t rows, int64_t block, Fn&& fn) {
    if (rows <= 0) return;
    const int64_t n = (rows + block - 1) / block;
    Run(static_cast<int>(n), [&](int task, int slot) {
      const int64_t r0 = task * block;
      fn(r0, r0 + block < rows ? r0 + block : rows, slot);
    });
  }

  // fn(slot) once on every slot, each call on that slot's own thread (no task moves): for
  // per-slot buffers that the thread using them allocates and first touches (measured: bf16
  // attention's per-slot score buffers, carved from one allocation of the calling thread,
  // made the other slot's QK^T and softmax 13-40 % slower; allocated by their own thread,
  // both slots run at the same speed).
  template <typename Fn>
  void RunOnEverySlot(Fn&& fn) {
    if (workers_.empty()) {
      fn(0);
      return;
    }
    auto task = [&fn](int, int slot) { fn(slot); };
    using T = decltype(task);
    RunErased(
        threads(), [](void* ctx, int t, int slot) { (*static_cast<T*>(ctx))(t, slot); }, &task,
        /*per_slot=*/true);
  }

  template <typename Fn>
  void Run(int num_tasks, Fn&& fn) {
    using F = std::remove_reference_t<Fn>;
    if (num_tasks <= 0) return;
    if (workers_.empty() || num_tasks == 1) {
      for (int t = 0; t < num_tasks; ++t) fn(t, 0);
      return;
    }
    RunErased(
        num_tasks, [](void* ctx, int task, int slot) { (*static_cast<F*>(ctx))(task, slot); },
        const_cast<void*>(static_cast<const void*>(&fn)));
  }

 private:
  using Trampoline = void (*)(void* ctx, int task, int slot);
  // per_slot: each slot runs task == its slot only (RunOnEverySlot).
  void RunErased(int num_tasks, Trampoline fn, void* ctx, bool per_slot = false);
  void WorkerLoop(int slot);
  void Drain(int slot);
  int RangeBegin(int slot) const;

  static constexpr std::chrono::microseconds kSpin{20};

  std::vector<std::thread> workers_;
  std::mutex mu_;
  std::condition_variable wake_, done_;
  // The current job (written before generation_ is bumped with release order).
  Trampoline fn_ = nullptr;
  void* ctx_ = nullptr;
  int num_tasks_ = 0;
  bool per_slot_ = false;
  // Slot s's range of the current job's tasks is [RangeBegin(s), RangeBegin(s + 1)); next_[s] is
  // the next unclaimed task of it (claimed by its owner first, then by any slot that is done).
  struct alignas(64) PaddedCounter {
    std::atomic<int> value{0};
  };
  std::vector<PaddedCounter> next_;
  std::atomic<int> active_{0};       // workers still inside the current job
  std::atomic<long> generation_{0};  // bumped under mu_
  std::atomic<bool> stop_{false};    // set under mu_
};

}  // namespace lodge::nn::ops

#endif  // LODGE_COMMON_NN_OPS_INTRA_OP_POOL_H_
