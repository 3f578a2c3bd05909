// lodge-worker: a cluster worker running pipeline::RunSegment (flags: worker/worker_main.h,
// `lodge-worker --help`).
#include "worker/pipeline_executor.h"
#include "worker/worker_main.h"

int main(int argc, char** argv) {
  return lodge::worker::WorkerMain(
      argc, argv,
      lodge::worker::PrecisionExecutorFactory(
          [](const std::string& model, lodge::nn::ops::Precision precision)
              -> lodge::StatusOr<std::unique_ptr<lodge::worker::SegmentExecutor>> {
            auto executor = lodge::worker::PipelineExecutor::Load(model, precision);
            if (!executor.ok()) return executor.status();
            return std::unique_ptr<lodge::worker::SegmentExecutor>(*std::move(executor));
          }));
}
