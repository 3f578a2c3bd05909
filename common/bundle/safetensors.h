// Reading and writing safetensors files (https://huggingface.co/docs/safetensors: an 8-byte
// little-endian header length N, N bytes of JSON {name: {dtype, shape, data_offsets}, optional
// "__metadata__": {str: str}}, then the tensor bytes; offsets are relative to the byte buffer).
//
// The parser is strict and overflow-safe: the header length must fit the file, the JSON must
// parse, every entry must have a string dtype, a non-negative integer shape and
// 0 <= begin <= end <= buffer size, its byte count must equal numel * dtype size (computed with
// overflow checks), and ranges must not overlap. Errors are DataLoss naming the file and the
// tensor. The writer lays tensors out contiguously in the given order with the data buffer
// 64-byte aligned in the file (header padded with spaces, as the format allows) and writes
// atomically (temp file, fsync, rename).
//
// Hand-written: no Debian package provides a C/C++ safetensors library; the format is ~100 lines
// on top of nlohmann_json.
//
// Thread-safety: pure functions.
#ifndef LODGE_COMMON_BUNDLE_SAFETENSORS_H_
#define LODGE_COMMON_BUNDLE_SAFETENSORS_H_

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "common/base/status.h"

namespace lodge::bundle {

struct SafetensorsEntry {
  std::string name;
  std::string dtype;  // "F32", "F16", "I64", ... as written
  std::vector<int64_t> shape;
  uint64_t begin = 0;  // absolute byte offsets in the file, begin <= end <= file size
  uint64_t end = 0;
};

struct SafetensorsHeader {
  std::vector<SafetensorsEntry> tensors;  // in header (name) order
  std::map<std::string, std::string> metadata;
  uint64_t data_start = 0;  // 8 + N
};

// Upper bound for the JSON header (the safetensors reference implementation uses 100 MB).
inline constexpr uint64_t kMaxSafetensorsHeaderBytes = 100ull << 20;

// Parses and validates the header of a safetensors file held in [data, data + size).
StatusOr<SafetensorsHeader> ParseSafetensorsHeader(const uint8_t* data, size_t size,
                                                   const std::string& path_for_errors);

// Bytes per element of a safetensors dtype ("F32" -> 4); 0 for an unknown dtype.
size_t SafetensorsDtypeSize(const std::string& dtype);

struct Float32Tensor {
  std::string name;
  std::vector<int64_t> shape;
  const float* data = nullptr;  // numel values, row-major
};

// Writes float32 tensors (dtype "F32") in the given order plus string metadata. Names must be
// unique and must not be "__metadata__" (InvalidArgument otherwise).
Status WriteSafetensors(const std::string& path, const std::vector<Float32Tensor>& tensors,
                        const std::map<std::string, std::string>& metadata);

}  // namespace lodge::bundle

#endif  // LODGE_COMMON_BUNDLE_SAFETENSORS_H_
