// Durations as people type them: "30s", "500ms", "1.5s", "2m", "1h", "7d"; "0" alone is zero,
// any other value needs a unit. One parser for every flag that takes a time (the `lodge` CLI's
// timeouts and the daemons' heartbeats, deadlines and delays through common/flags/flags.h, and
// lodge-coordinator --keep-finished), so that a spelling means the same everywhere.
#ifndef LODGE_COMMON_BASE_DURATION_H_
#define LODGE_COMMON_BASE_DURATION_H_

#include <chrono>
#include <string>

#include "common/base/status.h"

namespace lodge {

// The milliseconds of `text`; InvalidArgument "<flag> <text>: expected a duration such as ..."
// for anything else (no unit, a negative or non-finite number, over 1e15 ms).
StatusOr<std::chrono::milliseconds> ParseDuration(const std::string& text, const std::string& flag);

}  // namespace lodge

#endif  // LODGE_COMMON_BASE_DURATION_H_
