#include "coordinator/shared_input.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>

#include "common/base/file_util.h"

namespace lodge::coordinator {
namespace {

constexpr size_t kReadChunkBytes = size_t{1} << 20;  // deadline checked once per MiB

StatusOr<FileForReading> OpenShared(const std::string& path, size_t max_bytes,
                                    const std::string& what) {
  FileForReading f;
  f.fd = UniqueFd(::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC));
  if (f.fd.get() < 0) return ErrnoToStatus(errno, what + ": cannot open " + path);
  struct stat st {};
  if (::fstat(f.fd.get(), &st) != 0) return ErrnoToStatus(errno, what + ": cannot stat " + path);
  if (!S_ISREG(st.st_mode)) {
    return InvalidArgumentError(what + ": " + path +
                                " is not a regular file (a FIFO, device, socket or directory "
                                "could block or never end)");
  }
  if (st.st_size < 0 || static_cast<uint64_t>(st.st_size) > max_bytes) {
    return ResourceExhaustedError(what + ": " + path + " is " + std::to_string(st.st_size) +
                                  " bytes, over the limit of " + std::to_string(max_bytes) +
                                  " bytes (--max-message-mb)");
  }
  f.size = static_cast<size_t>(st.st_size);
  return f;
}

}  // namespace

Status CheckSharedFile(const std::string& path, size_t max_bytes, const std::string& what) {
  return OpenShared(path, max_bytes, what).status();
}

StatusOr<std::string> ReadSharedFile(const std::string& path, size_t max_bytes,
                                     const std::string& what, std::chrono::milliseconds deadline) {
  const auto give_up = std::chrono::steady_clock::now() + deadline;
  LODGE_ASSIGN_OR_RETURN(FileForReading f, OpenShared(path, max_bytes, what));
  std::string out(f.size, '\0');
  size_t done = 0;
  while (done < out.size()) {
    if (std::chrono::steady_clock::now() > give_up) {
      return DeadlineExceededError(what + ": reading " + path + " took over " +
                                   std::to_string(deadline.count()) + " ms");
    }
    const size_t want = std::min(kReadChunkBytes, out.size() - done);
    const ssize_t n = ::read(f.fd.get(), out.data() + done, want);
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      return ErrnoToStatus(errno, what + ": cannot read " + path);
    }
    if (n == 0) break;
    done += static_cast<size_t>(n);
  }
  char extra = 0;
  if (done != f.size || ::read(f.fd.get(), &extra, 1) > 0) {
    return DataLossError(what + ": " + path + " changed size while it was read");
  }
  return out;
}

}  // namespace lodge::coordinator
