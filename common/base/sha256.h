// SHA-256 (OpenSSL EVP) of byte ranges and files, as lower-case hex. Used for bundle provenance
// and for the model hash that workers and coordinator compare.
#ifndef LODGE_COMMON_BASE_SHA256_H_
#define LODGE_COMMON_BASE_SHA256_H_

#include <cstddef>
#include <functional>
#include <string>

#include "common/base/status.h"

namespace lodge {

std::string Sha256Hex(const void* data, size_t size);
// The same digest, fed `chunk` bytes at a time; after_chunk(p, n) is called after each chunk
// (e.g. to release the pages of a mapped file that were just read).
std::string Sha256HexChunked(const void* data, size_t size, size_t chunk,
                             const std::function<void(const void*, size_t)>& after_chunk);
StatusOr<std::string> Sha256HexOfFile(const std::string& path);

}  // namespace lodge

#endif  // LODGE_COMMON_BASE_SHA256_H_
