// lodge-worker with the fake executor (tests only): the product command line (WorkerMain) with
// FakeExecutor. Prints "STARTED <job> <window> <attempt>" on stdout when a segment starts and
// "CANCELLED <job> <window> <attempt>" when a blocked one is cancelled, so a test can act
// mid-segment without sleeping. LODGE_FAKE_BLOCK_WINDOW=i makes window i block until
// cancelled (LODGE_FAKE_BLOCK_FIRST_ONLY=1: its first attempt only). LODGE_FAKE_NUMERICS=s
// makes it report numerics s (another CPU or build) instead of the fake default. Global tasks print
// "GLOBAL-STARTED <job> <window> <attempt>"; LODGE_FAKE_BLOCK_GLOBAL=g blocks global window g.
#include <cstdio>
#include <cstdlib>

#include "tests/cluster/fake_pipeline.h"
#include "worker/worker_main.h"

int main(int argc, char** argv) {
  const char* block = std::getenv("LODGE_FAKE_BLOCK_WINDOW");
  const bool first_only = std::getenv("LODGE_FAKE_BLOCK_FIRST_ONLY") != nullptr;
  const char* numerics = std::getenv("LODGE_FAKE_NUMERICS");
  const char* block_global = std::getenv("LODGE_FAKE_BLOCK_GLOBAL");
  return lodge::worker::WorkerMain(
      argc, argv, [block, first_only, numerics, block_global](const std::string& model) {
        auto executor = std::make_unique<lodge::testing::FakeExecutor>("fake:" + model);
        if (numerics != nullptr) executor->numerics_value = numerics;
        if (block != nullptr) executor->block_window = std::atoi(block);
        executor->block_first_attempt_only = first_only;
        auto print = [](const char* what, const lodge::v1::SegmentTask& t) {
          std::printf("%s %s %d %d\n", what, t.job_id().c_str(), t.window_index(), t.attempt());
          std::fflush(stdout);
        };
        executor->on_start = [print](const lodge::v1::SegmentTask& t) { print("STARTED", t); };
        executor->on_cancelled = [print](const lodge::v1::SegmentTask& t) {
          print("CANCELLED", t);
        };
        if (block_global != nullptr) executor->block_global_window = std::atoi(block_global);
        executor->on_global_start = [](const lodge::v1::GlobalTask& t) {
          std::printf("GLOBAL-STARTED %s %d %d\n", t.job_id().c_str(), t.window_index(),
                      t.attempt());
          std::fflush(stdout);
        };
        return lodge::StatusOr<std::unique_ptr<lodge::worker::SegmentExecutor>>(
            std::move(executor));
      });
}
