#include "common/base/file_util.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <filesystem>

namespace lodge {

UniqueFd& UniqueFd::operator=(UniqueFd&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = other.Release();
  }
  return *this;
}

UniqueFd::~UniqueFd() {
  if (fd_ >= 0) ::close(fd_);
}

int UniqueFd::Release() {
  const int fd = fd_;
  fd_ = -1;
  return fd;
}

StatusOr<FileForReading> OpenForReading(const std::string& path) {
  FileForReading f;
  f.fd = UniqueFd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (f.fd.get() < 0) return ErrnoToStatus(errno, "cannot open " + path);
  struct stat st {};
  if (::fstat(f.fd.get(), &st) != 0) return ErrnoToStatus(errno, "cannot stat " + path);
  if (S_ISDIR(st.st_mode)) return InvalidArgumentError(path + " is a directory, not a file");
  f.size = static_cast<size_t>(st.st_size);
  return f;
}

StatusOr<std::vector<uint8_t>> ReadFileBytes(const std::string& path) {
  LODGE_ASSIGN_OR_RETURN(FileForReading f, OpenForReading(path));
  std::vector<uint8_t> out(f.size);
  size_t done = 0;
  while (done < out.size()) {
    const ssize_t n = ::read(f.fd.get(), out.data() + done, out.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return ErrnoToStatus(errno, "cannot read " + path);
    }
    if (n == 0) break;
    done += static_cast<size_t>(n);
  }
  out.resize(done);
  return out;
}

StatusOr<std::string> ReadFileString(const std::string& path) {
  LODGE_ASSIGN_OR_RETURN(std::vector<uint8_t> bytes, ReadFileBytes(path));
  return std::string(bytes.begin(), bytes.end());
}

Status WriteFileAtomically(const std::string& path, const void* data, size_t size) {
  // mkostemp: a fresh name next to `path` (so the rename is atomic), unique across threads and
  // processes.
  std::string tmp = path + ".tmp.XXXXXX";
  UniqueFd fd(::mkostemp(tmp.data(), O_CLOEXEC));
  if (fd.get() < 0) return ErrnoToStatus(errno, "cannot create " + path);
  const auto fail = [&](int err, const std::string& what) {
    ::unlink(tmp.c_str());
    return ErrnoToStatus(err, what + path);
  };
  if (::fchmod(fd.get(), 0644) != 0) return fail(errno, "cannot chmod ");  // mkostemp makes 0600
  const auto* p = static_cast<const uint8_t*>(data);
  size_t done = 0;
  while (done < size) {
    const ssize_t n = ::write(fd.get(), p + done, size - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return fail(errno, "cannot write ");
    }
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd.get()) != 0) return fail(errno, "cannot write ");
  if (::close(fd.Release()) != 0) return fail(errno, "cannot write ");
  if (::rename(tmp.c_str(), path.c_str()) != 0) return fail(errno, "cannot rename into ");
  // The rename itself survives a crash only once the directory is on disk.
  const std::string dir = std::filesystem::path(path).parent_path().string();
  UniqueFd dir_fd(::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (dir_fd.get() >= 0 && ::fsync(dir_fd.get()) != 0 && errno != EINVAL) {
    return ErrnoToStatus(errno, "cannot sync the directory of " + path);
  }
  return OkStatus();
}

Status MakeDirectories(const std::string& path) {
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  if (ec) return ErrnoToStatus(ec.value(), "cannot create directory " + path);
  return OkStatus();
}

}  // namespace lodge
