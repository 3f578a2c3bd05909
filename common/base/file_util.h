// Whole-file reads and crash-safe writes.
//
// WriteFileAtomically writes to "<path>.tmp.<pid>.<n>" in the same directory, fsyncs it and
// renames it over <path>, so a reader sees either the old or the new file, never a torn one,
// and a full disk leaves the old file intact. Every error names the path.
#ifndef LODGE_COMMON_BASE_FILE_UTIL_H_
#define LODGE_COMMON_BASE_FILE_UTIL_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "common/base/status.h"

namespace lodge {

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
