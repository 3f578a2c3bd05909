// Whole-file reads and crash-safe writes.
//
// WriteFileAtomically writes to a fresh "<path>.tmp.XXXXXX" (mkostemp) in the same directory,
// fsyncs it, renames it over <path> (mode 0644) and fsyncs the directory, so a reader sees
// either the old or the new file, never a torn one, a crash after it returns keeps the new one,
// and a full disk leaves the old file intact. Every error names the path.
#ifndef LODGE_COMMON_BASE_FILE_UTIL_H_
#define LODGE_COMMON_BASE_FILE_UTIL_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "common/base/status.h"

namespace lodge {

// An owned file descriptor, closed on destruction (-1: none).
class UniqueFd {
 public:
  UniqueFd() = default;
  explicit UniqueFd(int fd) : fd_(fd) {}
  UniqueFd(UniqueFd&& other) noexcept : fd_(other.Release()) {}
  UniqueFd& operator=(UniqueFd&& other) noexcept;
  UniqueFd(const UniqueFd&) = delete;
  UniqueFd& operator=(const UniqueFd&) = delete;
  ~UniqueFd();
  int get() const { return fd_; }
  int Release();

 private:
  int fd_ = -1;
};

// A regular file (or anything that is not a directory) opened read-only, with its size.
struct FileForReading {
  UniqueFd fd;
  size_t size = 0;
};
// Errors name the path: cannot open / cannot stat / is a directory.
StatusOr<FileForReading> OpenForReading(const std::string& path);

StatusOr<std::vector<uint8_t>> ReadFileBytes(const std::string& path);
StatusOr<std::string> ReadFileString(const std::string& path);
Status WriteFileAtomically(const std::string& path, const void* data, size_t size);
inline Status WriteFileAtomically(const std::string& path, std::string_view text) {
  return WriteFileAtomically(path, text.data(), text.size());
}
// Creates a directory and its parents (like mkdir -p). OK if it exists.
Status MakeDirectories(const std::string& path);

}  // namespace lodge

#endif  // LODGE_COMMON_BASE_FILE_UTIL_H_
