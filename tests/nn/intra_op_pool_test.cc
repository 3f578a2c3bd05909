// Tests of ops::IntraOpPool: every task runs once on a slot in range, for any thread and task
// count; a slot that finishes its own range takes the tasks left in another's.
#include "common/nn/ops/intra_op_pool.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <vector>

namespace lodge::nn {
namespace {

TEST(IntraOpPool, RunsEveryTaskOnceOnASlotInRange) {
  for (const int threads : {1, 2, 3, 5}) {
    ops::IntraOpPool pool(threads);
    EXPECT_EQ(pool.threads(), threads);
    for (const int tasks : {0, 1, 2, 7, 100, 1000}) {
      std::vector<std::atomic<int>> runs(static_cast<size_t>(tasks));
      std::atomic<int> bad_slot{0};
      pool.Run(tasks, [&](int task, int slot) {
        runs[static_cast<size_t>(task)].fetch_add(1);
        if (slot < 0 || slot >= threads) bad_slot.fetch_add(1);
      });
      for (int t = 0; t < tasks; ++t) {
        EXPECT_EQ(runs[static_cast<size_t>(t)].load(), 1) << threads << " threads, task " << t;
      }
      EXPECT_EQ(bad_slot.load(), 0);
    }
  }
}

// Task 0 waits until tasks 1..3 (the rest of its slot's range [0, 4) of 8 tasks on 2 threads)
// are done. Whichever slot holds task 0, only the other one can run them: the caller's range
// is finished by the worker once its own range [4, 8) is done. Without stealing this would
// wait forever; the wait gives up after 60 s so that a regression fails instead of hanging.
TEST(IntraOpPool, ASlotTakesTheTasksLeftInAnothersRange) {
  ops::IntraOpPool pool(2);
  for (int round = 0; round < 20; ++round) {
    std::atomic<int> done_1_to_3{0}, total{0};
    bool gave_up = false;
    pool.Run(8, [&](int task, int) {
      if (task == 0) {
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
        while (done_1_to_3.load() < 3) {
          if (std::chrono::steady_clock::now() > deadline) {
            gave_up = true;
            break;
          }
        }
      } else if (task < 4) {
        done_1_to_3.fetch_add(1);
      }
      total.fetch_add(1);
    });
    ASSERT_FALSE(gave_up) << "round " << round;
    EXPECT_EQ(total.load(), 8);
  }
}

}  // namespace
}  // namespace lodge::nn
