// CoordinatorMain: the `lodge-coordinator` command line (flags -> CoordinatorOptions), shared
// by the product executable (coordinator/main.cc, pipeline backend) and the test executable
// (tests/cluster, fake backend) so both run the same code. `make_backend(model_path)` builds
// the JobBackend. Prints "LISTENING workers=<endpoint> clients=<endpoint>" on stdout once bound
// (tests read the resolved `tcp://127.0.0.1:*` ports from it), serves until SIGTERM/SIGINT,
// and returns the process exit code.
#ifndef LODGE_COORDINATOR_COORDINATOR_MAIN_H_
#define LODGE_COORDINATOR_COORDINATOR_MAIN_H_

#include <functional>
#include <memory>
#include <string>

#include "common/base/status.h"
#include "coordinator/job_backend.h"
#include "coordinator/scheduler.h"

namespace lodge::coordinator {

using BackendFactory =
    std::function<StatusOr<std::unique_ptr<JobBackend>>(const std::string& model_path)>;

// --keep-finished: all digits is a count of ended jobs kept (keep_finished_count), anything else
// a duration (common/base/duration.h: "7d", "12h"; keep_finished_for). InvalidArgument naming
// the flag otherwise.
Status ParseKeepFinished(const std::string& text, SchedulerOptions* options);

int CoordinatorMain(int argc, char** argv, const BackendFactory& make_backend);

}  // namespace lodge::coordinator

#endif  // LODGE_COORDINATOR_COORDINATOR_MAIN_H_
