#include "common/base/mapped_file.h"

#include <sys/mman.h>

#include <cerrno>
#include <utility>

#include "common/base/file_util.h"

namespace lodge {

StatusOr<MappedFile> MappedFile::Open(const std::string& path) {
  LODGE_ASSIGN_OR_RETURN(FileForReading f, OpenForReading(path));
  if (f.size == 0) return MappedFile(path, nullptr, 0);
  void* p = ::mmap(nullptr, f.size, PROT_READ, MAP_PRIVATE, f.fd.get(), 0);
  if (p == MAP_FAILED) return ErrnoToStatus(errno, "cannot mmap " + path);
  ::posix_madvise(p, f.size, POSIX_MADV_WILLNEED);
  return MappedFile(path, static_cast<const uint8_t*>(p), f.size);
}

MappedFile::MappedFile(MappedFile&& other) noexcept
    : path_(std::move(other.path_)),
      data_(std::exchange(other.data_, nullptr)),
      size_(std::exchange(other.size_, 0)) {}

MappedFile& MappedFile::operator=(MappedFile&& other) noexcept {
  if (this != &other) {
    if (data_) ::munmap(const_cast<uint8_t*>(data_), size_);
    path_ = std::move(other.path_);
    data_ = std::exchange(other.data_, nullptr);
    size_ = std::exchange(other.size_, 0);
  }
  return *this;
}

MappedFile::~MappedFile() {
  if (data_) ::munmap(const_cast<uint8_t*>(data_), size_);
}

}  // namespace lodge
