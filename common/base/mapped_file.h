// A read-only memory-mapped file (RAII). The mapping lives as long as the object; views into
// it (e.g. tensors of a bundle) must not outlive it. Movable, not copyable. Thread-safe for
// concurrent reads.
#ifndef LODGE_COMMON_BASE_MAPPED_FILE_H_
#define LODGE_COMMON_BASE_MAPPED_FILE_H_

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "common/base/status.h"

namespace lodge {

class MappedFile {
 public:
  // Maps the whole file. Errors: NotFound / PermissionDenied / DataLoss (empty file allowed:
  // size() == 0, data() == nullptr).
  static StatusOr<MappedFile> Open(const std::string& path);

  MappedFile(MappedFile&& other) noexcept;
  MappedFile& operator=(MappedFile&& other) noexcept;
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  ~MappedFile();

  const uint8_t* data() const { return data_; }
  size_t size() const { return size_; }
  const std::string& path() const { return path_; }

 private:
  MappedFile(std::string path, const uint8_t* data, size_t size)
      : path_(std::move(path)), data_(data), size_(size) {}
  std::string path_;
  const uint8_t* data_ = nullptr;
  size_t size_ = 0;
};

}  // namespace lodge

#endif  // LODGE_COMMON_BASE_MAPPED_FILE_H_
