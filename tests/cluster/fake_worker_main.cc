// lodge-worker with the fake executor (tests only): the product command line (WorkerMain) with
// FakeExecutor. Prints "STARTED <job> <window> <attempt>" on stdout when a segment starts, so
// a test can act mid-segment without sleeping. LODGE_FAKE_BLOCK_WINDOW=i makes window i block
// until cancelled.
#include <cstdio>
#include <cstdlib>

#include "tests/cluster/fake_pipeline.h"
#include "worker/worker_main.h"

int main(int argc, char** argv) {
  const char* block = std::getenv("LODGE_FAKE_BLOCK_WINDOW");
  return lodge::worker::WorkerMain(argc, argv, [block](const std::string& model) {
    auto executor = std::make_unique<lodge::testing::FakeExecutor>("fake:" + model);
    if (block != nullptr) executor->block_window = std::atoi(block);
    executor->on_start = [](const lodge::v1::SegmentTask& t) {
      std::printf("STARTED %s %d %d\n", t.job_id().c_str(), t.window_index(), t.attempt());
      std::fflush(stdout);
    };
    return lodge::StatusOr<std::unique_ptr<lodge::worker::SegmentExecutor>>(std::move(executor));
  });
}
