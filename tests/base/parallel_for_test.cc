#include "common/base/parallel_for.h"

#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <vector>

namespace lodge {
namespace {

TEST(ParallelFor, RunsEveryTaskOnceWithWorkersInRange) {
  for (int threads : {1, 3, 8}) {
    std::vector<std::atomic<int>> runs(100);
    std::atomic<bool> bad_worker{false};
    const Status s = ParallelFor(100, threads, [&](int task, int worker) {
      if (worker < 0 || worker >= threads) bad_worker = true;
      ++runs[task];
      return OkStatus();
    });
    EXPECT_TRUE(s.ok()) << s.ToString();
    EXPECT_FALSE(bad_worker);
    for (int i = 0; i < 100; ++i) EXPECT_EQ(runs[i].load(), 1) << "task " << i;
  }
  EXPECT_TRUE(ParallelFor(0, 4, [](int, int) { return InternalError("never"); }).ok());
}

TEST(ParallelFor, ReturnsTheErrorOfTheLowestFailingTask) {
  for (int threads : {1, 4}) {
    const Status s = ParallelFor(50, threads, [](int task, int) {
      if (task == 7 || task == 30) return InvalidArgumentError("task " + std::to_string(task));
      return OkStatus();
    });
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(s.message().find("task 7"), std::string::npos) << s.ToString();
  }
}

TEST(ParallelFor, AnExceptionBecomesAnInternalError) {
  const Status s = ParallelFor(4, 2, [](int task, int) -> Status {
    if (task == 2) throw std::runtime_error("boom");
    return OkStatus();
  });
  EXPECT_EQ(s.code(), StatusCode::kInternal);
  EXPECT_NE(s.message().find("boom"), std::string::npos) << s.ToString();
}

TEST(ParallelRanges, CutsContiguousRangesThatCoverEverything) {
  for (int parts : {1, 3, 7}) {
    std::vector<std::atomic<int>> hits(20);
    std::vector<std::pair<int64_t, int64_t>> ranges(parts);
    ParallelRanges(20, parts, [&](int part, int64_t b, int64_t e) {
      ranges[part] = {b, e};
      for (int64_t i = b; i < e; ++i) ++hits[i];
    });
    for (int i = 0; i < 20; ++i) EXPECT_EQ(hits[i].load(), 1) << i;
    for (int p = 0; p < parts; ++p) {
      EXPECT_EQ(ranges[p].first, 20 * p / parts);
      EXPECT_EQ(ranges[p].second, 20 * (p + 1) / parts);
    }
  }
}

TEST(ResolveThreads, NonPositiveMeansAllCores) {
  EXPECT_EQ(ResolveThreads(3), 3);
  EXPECT_GE(ResolveThreads(0), 1);
  EXPECT_GE(ResolveThreads(-1), 1);
}

}  // namespace
}  // namespace lodge
