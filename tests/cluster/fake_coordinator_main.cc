// lodge-coordinator with the fake backend (tests only): the product command line
// (CoordinatorMain) with FakeBackend. The model hash is "fake:" + the --model text.
#include "coordinator/coordinator_main.h"
#include "tests/cluster/fake_pipeline.h"

int main(int argc, char** argv) {
  return lodge::coordinator::CoordinatorMain(argc, argv, [](const std::string& model) {
    return lodge::StatusOr<std::unique_ptr<lodge::coordinator::JobBackend>>(
        std::make_unique<lodge::testing::FakeBackend>("fake:" + model));
  });
}
