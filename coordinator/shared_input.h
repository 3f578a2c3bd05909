// Shared inputs: files a client names in a job (JobSpec.features_path, on storage shared with
// the coordinator). Every such path is hostile: it may be a FIFO or a device whose open or read
// blocks, a sparse file of a terabyte, or a file that changes while it is read. So a shared
// path is opened O_NONBLOCK (a FIFO's open returns at once), must be a regular file (fstat on
// the opened descriptor, no check-then-open race), must not exceed `max_bytes` (checked before
// anything is allocated), and is read in chunks against a deadline.
//
// CheckSharedFile is cheap (open + fstat, no read) and runs on the coordinator's server thread
// at submit time; ReadSharedFile runs on the background pool before the global stage.
//
// Thread safety: pure functions; any thread.
#ifndef LODGE_COORDINATOR_SHARED_INPUT_H_
#define LODGE_COORDINATOR_SHARED_INPUT_H_

#include <chrono>
#include <cstddef>
#include <string>

#include "common/base/status.h"

namespace lodge::coordinator {

// A full-length song's features are a few MiB; a read slower than this is a stalled mount.
inline constexpr std::chrono::milliseconds kSharedReadDeadline{std::chrono::seconds(60)};

// INVALID_ARGUMENT (not a regular file, e.g. a FIFO or a device), RESOURCE_EXHAUSTED (over
// max_bytes) or the open error, each naming `what` and the path.
Status CheckSharedFile(const std::string& path, size_t max_bytes, const std::string& what);
// The whole file; the errors above, DEADLINE_EXCEEDED past `deadline`, DATA_LOSS if the file
// changed size while read.
StatusOr<std::string> ReadSharedFile(const std::string& path, size_t max_bytes,
                                     const std::string& what,
                                     std::chrono::milliseconds deadline = kSharedReadDeadline);

}  // namespace lodge::coordinator

#endif  // LODGE_COORDINATOR_SHARED_INPUT_H_
