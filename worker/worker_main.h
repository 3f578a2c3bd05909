// WorkerMain: the `lodge-worker` command line (flags -> WorkerOptions), shared by the product
// executable (worker/main.cc, pipeline executor) and the test executable (tests/cluster, fake
// executor) so both run the same code. Serves until SIGTERM/SIGINT (then hands back its
// segments) and returns the process exit code.
#ifndef LODGE_WORKER_WORKER_MAIN_H_
#define LODGE_WORKER_WORKER_MAIN_H_

#include <functional>
#include <memory>
#include <string>

#include "common/base/status.h"
#include "common/nn/ops/gemm.h"
#include "worker/segment_executor.h"

namespace lodge::worker {

using ExecutorFactory =
    std::function<StatusOr<std::unique_ptr<SegmentExecutor>>(const std::string& model_path)>;

int WorkerMain(int argc, char** argv, const ExecutorFactory& make_executor);

// The product's factory also gets `--precision fp32|bf16` (the networks' GEMM precision).
using PrecisionExecutorFactory = std::function<StatusOr<std::unique_ptr<SegmentExecutor>>(
    const std::string& model_path, nn::ops::Precision precision)>;
int WorkerMain(int argc, char** argv, const PrecisionExecutorFactory& make_executor);

}  // namespace lodge::worker

#endif  // LODGE_WORKER_WORKER_MAIN_H_
