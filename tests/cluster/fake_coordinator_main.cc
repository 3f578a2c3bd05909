// lodge-coordinator with the fake backend (tests only): the product command line
// (CoordinatorMain) with FakeBackend. The model hash is "fake:" + the --model text.
// LODGE_FAKE_PLAN_KILL=1 makes every global stage SIGKILL the process (a coordinator killed
// during the stage, e.g. for memory), for the crash-loop test; LODGE_FAKE_FAIL_WRITE_OUTPUTS=n
// makes the first n jobs' outputs fail as on a full disk.
#include <signal.h>

#include <cstdlib>

#include "coordinator/coordinator_main.h"
#include "tests/cluster/fake_pipeline.h"

int main(int argc, char** argv) {
  const bool kill_in_plan = std::getenv("LODGE_FAKE_PLAN_KILL") != nullptr;
  const char* fail_outputs = std::getenv("LODGE_FAKE_FAIL_WRITE_OUTPUTS");
  return lodge::coordinator::CoordinatorMain(
      argc, argv, [kill_in_plan, fail_outputs](const std::string& model) {
        auto backend = std::make_unique<lodge::testing::FakeBackend>("fake:" + model);
        if (fail_outputs != nullptr) backend->fail_write_outputs = std::atoi(fail_outputs);
        if (kill_in_plan) backend->on_plan = [](const lodge::v1::JobSpec&) { ::raise(SIGKILL); };
        return lodge::StatusOr<std::unique_ptr<lodge::coordinator::JobBackend>>(std::move(backend));
      });
}
