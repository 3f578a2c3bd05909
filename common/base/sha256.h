// SHA-256 (OpenSSL EVP) of byte ranges and files, as lower-case hex. Used for bundle provenance
// and for the model hash that workers and coordinator compare.
#ifndef LODGE_COMMON_BASE_SHA256_H_
#define LODGE_COMMON_BASE_SHA256_H_

#include <cstddef>
#include <string>

#include "common/base/status.h"

namespace lodge {

std::string Sha256Hex(const void* data, size_t size);
StatusOr<std::string> Sha256HexOfFile(const std::string& path);

}  // namespace lodge

#endif  // LODGE_COMMON_BASE_SHA256_H_
