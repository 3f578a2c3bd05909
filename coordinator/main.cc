// lodge-coordinator: the cluster's coordinator with the LODGE pipeline backend (flags:
// coordinator/coordinator_main.h, `lodge-coordinator --help`).
#include "coordinator/coordinator_main.h"
#include "coordinator/pipeline_backend.h"

int main(int argc, char** argv) {
  return lodge::coordinator::CoordinatorMain(
      argc, argv,
      [](const std::string& model)
          -> lodge::StatusOr<std::unique_ptr<lodge::coordinator::JobBackend>> {
        auto backend = lodge::coordinator::PipelineBackend::Load(model, /*threads=*/0);
        if (!backend.ok()) return backend.status();
        return std::unique_ptr<lodge::coordinator::JobBackend>(*std::move(backend));
      });
}
