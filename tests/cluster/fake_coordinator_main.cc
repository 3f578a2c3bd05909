// lodge-coordinator with the fake backend (tests only): the product command line
// (CoordinatorMain) with FakeBackend. The model hash is "fake:" + the --model text.
// LODGE_FAKE_PLAN_KILL=1 makes every global stage SIGKILL the process (a coordinator killed
// during the stage, e.g. for memory), for the crash-loop test.
#include <signal.h>

#include <cstdlib>

#include "coordinator/coordinator_main.h"
#include "tests/cluster/fake_pipeline.h"

int main(int argc, char** argv) {
  const bool kill_in_plan = std::getenv("LODGE_FAKE_PLAN_KILL") != nullptr;
  return lodge::coordinator::CoordinatorMain(argc, argv, [kill_in_plan](const std::string& model) {
    auto backend = std::make_unique<lodge::testing::FakeBackend>("fake:" + model);
    if (kill_in_plan) backend->on_plan = [](const lodge::v1::JobSpec&) { ::raise(SIGKILL); };
    return lodge::StatusOr<std::unique_ptr<lodge::coordinator::JobBackend>>(std::move(backend));
  });
}
