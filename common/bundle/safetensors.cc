#include "common/bundle/safetensors.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>
#include <set>

namespace lodge::bundle {
namespace {

using nlohmann::json;

constexpr uint64_t kDataAlignment = 64;  // our writer's choice; readers accept any alignment

bool MulOverflows(uint64_t a, uint64_t b, uint64_t* out) {
  return __builtin_mul_overflow(a, b, out);
}

Status EntryError(const std::string& path, const std::string& name, const std::string& what) {
  return DataLossError(path + ": tensor '" + name + "': " + what);
}

// A unique temp name beside `path`, fsync + rename on Commit, unlink on failure.
class AtomicFile {
 public:
  explicit AtomicFile(std::string path) : path_(std::move(path)) {}
  ~AtomicFile() {
    if (file_) std::fclose(file_);
    if (!committed_ && !tmp_.empty()) ::unlink(tmp_.c_str());
  }
  Status Open() {
    tmp_ = path_ + ".tmp." + std::to_string(::getpid());
    file_ = std::fopen(tmp_.c_str(), "wb");
    if (!file_) return ErrnoToStatus(errno, "cannot create " + tmp_ + " (for " + path_ + ")");
    return OkStatus();
  }
  Status Write(const void* data, size_t size) {
    if (size && std::fwrite(data, 1, size, file_) != size) {
      return ErrnoToStatus(errno, "cannot write " + path_);
    }
    return OkStatus();
  }
  Status Commit() {
    if (std::fflush(file_) != 0) return ErrnoToStatus(errno, "cannot write " + path_);
    if (::fsync(::fileno(file_)) != 0) return ErrnoToStatus(errno, "cannot fsync " + path_);
    const int rc = std::fclose(file_);
    file_ = nullptr;
    if (rc != 0) return ErrnoToStatus(errno, "cannot close " + path_);
    if (std::rename(tmp_.c_str(), path_.c_str()) != 0) {
      return ErrnoToStatus(errno, "cannot rename " + tmp_ + " to " + path_);
    }
    committed_ = true;
    return OkStatus();
  }

 private:
  std::string path_;
  std::string tmp_;
  std::FILE* file_ = nullptr;
  bool committed_ = false;
};

}  // namespace

size_t SafetensorsDtypeSize(const std::string& dtype) {
  if (dtype == "F64" || dtype == "I64" || dtype == "U64") return 8;
  if (dtype == "F32" || dtype == "I32" || dtype == "U32") return 4;
  if (dtype == "F16" || dtype == "BF16" || dtype == "I16" || dtype == "U16") return 2;
  if (dtype == "I8" || dtype == "U8" || dtype == "BOOL" || dtype == "F8_E4M3" ||
      dtype == "F8_E5M2") {
    return 1;
  }
  return 0;
}

StatusOr<SafetensorsHeader> ParseSafetensorsHeader(const uint8_t* data, size_t size,
                                                   const std::string& path) {
  if (size < 8) {
    return DataLossError(path + ": not a safetensors file (" + std::to_string(size) +
                         " bytes, shorter than the 8-byte header length)");
  }
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | data[i];
  if (n > kMaxSafetensorsHeaderBytes || n > size - 8) {
    return DataLossError(path + ": safetensors header length " + std::to_string(n) +
                         " exceeds the file size " + std::to_string(size) +
                         " (truncated or not a safetensors file)");
  }
  SafetensorsHeader header;
  header.data_start = 8 + n;
  const uint64_t buffer_size = size - header.data_start;
  const json j = json::parse(data + 8, data + 8 + n, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) {
    return DataLossError(path + ": safetensors header is not a JSON object");
  }
  for (const auto& [name, value] : j.items()) {
    if (name == "__metadata__") {
      if (!value.is_object()) return DataLossError(path + ": __metadata__ is not an object");
      for (const auto& [key, v] : value.items()) {
        if (!v.is_string()) {
          return DataLossError(path + ": __metadata__ value '" + key + "' is not a string");
        }
        header.metadata[key] = v.get<std::string>();
      }
      continue;
    }
    if (!value.is_object()) return EntryError(path, name, "header entry is not an object");
    SafetensorsEntry e;
    e.name = name;
    const auto dtype = value.find("dtype");
    const auto shape = value.find("shape");
    const auto offsets = value.find("data_offsets");
    if (dtype == value.end() || !dtype->is_string()) {
      return EntryError(path, name, "missing or non-string dtype");
    }
    e.dtype = dtype->get<std::string>();
    if (shape == value.end() || !shape->is_array()) {
      return EntryError(path, name, "missing or non-array shape");
    }
    uint64_t numel = 1;
    for (const json& d : *shape) {
      if (!d.is_number_unsigned()) {
        return EntryError(path, name, "shape holds a non-integer or negative dimension");
      }
      const uint64_t dim = d.get<uint64_t>();
      if (dim > (uint64_t{1} << 62) || MulOverflows(numel, dim, &numel)) {
        return EntryError(path, name, "shape overflows");
      }
      e.shape.push_back(static_cast<int64_t>(dim));
    }
    if (offsets == value.end() || !offsets->is_array() || offsets->size() != 2 ||
        !(*offsets)[0].is_number_unsigned() || !(*offsets)[1].is_number_unsigned()) {
      return EntryError(path, name, "data_offsets must be two non-negative integers");
    }
    const uint64_t begin = (*offsets)[0].get<uint64_t>();
    const uint64_t end = (*offsets)[1].get<uint64_t>();
    if (begin > end || end > buffer_size) {
      return EntryError(path, name,
                        "byte range [" + std::to_string(begin) + ", " + std::to_string(end) +
                            ") lies outside the " + std::to_string(buffer_size) +
                            "-byte data buffer (truncated file?)");
    }
    const size_t elem = SafetensorsDtypeSize(e.dtype);
    uint64_t bytes = 0;
    if (elem != 0 && (MulOverflows(numel, elem, &bytes) || bytes != end - begin)) {
      return EntryError(path, name,
                        "byte range of " + std::to_string(end - begin) +
                            " bytes does not match its shape and dtype " + e.dtype);
    }
    e.begin = header.data_start + begin;
    e.end = header.data_start + end;
    header.tensors.push_back(std::move(e));
  }
  // No two tensors may share bytes.
  std::vector<const SafetensorsEntry*> by_offset;
  for (const auto& e : header.tensors) by_offset.push_back(&e);
  std::sort(by_offset.begin(), by_offset.end(), [](auto* a, auto* b) {
    return a->begin != b->begin ? a->begin < b->begin : a->end < b->end;
  });
  for (size_t i = 1; i < by_offset.size(); ++i) {
    if (by_offset[i]->begin < by_offset[i - 1]->end) {
      return EntryError(path, by_offset[i]->name,
                        "byte range overlaps tensor '" + by_offset[i - 1]->name + "'");
    }
  }
  return header;
}

Status WriteSafetensors(const std::string& path, const std::vector<Float32Tensor>& tensors,
                        const std::map<std::string, std::string>& metadata) {
  json header = json::object();
  std::set<std::string> names;
  uint64_t offset = 0;
  for (const Float32Tensor& t : tensors) {
    if (t.name == "__metadata__" || !names.insert(t.name).second) {
      return InvalidArgumentError("safetensors writer: duplicate or reserved tensor name '" +
                                  t.name + "' for " + path);
    }
    uint64_t numel = 1;
    for (int64_t d : t.shape) {
      if (d < 0 || MulOverflows(numel, static_cast<uint64_t>(d), &numel)) {
        return InvalidArgumentError("safetensors writer: bad shape for tensor '" + t.name + "'");
      }
    }
    const uint64_t bytes = numel * sizeof(float);
    header[t.name] = {
        {"dtype", "F32"}, {"shape", t.shape}, {"data_offsets", {offset, offset + bytes}}};
    offset += bytes;
  }
  if (!metadata.empty()) header["__metadata__"] = metadata;
  std::string text = header.dump();
  // Pad with spaces so that the data buffer starts 64-byte aligned.
  const uint64_t unpadded = 8 + text.size();
  text.append((kDataAlignment - unpadded % kDataAlignment) % kDataAlignment, ' ');
  uint8_t len[8];
  uint64_t n = text.size();
  for (int i = 0; i < 8; ++i) len[i] = static_cast<uint8_t>(n >> (8 * i));

  AtomicFile file(path);
  LODGE_RETURN_IF_ERROR(file.Open());
  LODGE_RETURN_IF_ERROR(file.Write(len, sizeof len));
  LODGE_RETURN_IF_ERROR(file.Write(text.data(), text.size()));
  for (const Float32Tensor& t : tensors) {
    int64_t numel = 1;
    for (int64_t d : t.shape) numel *= d;
    static_assert(sizeof(float) == 4, "float32 expected");
    // Little-endian hosts only (x86-64, aarch64): the bytes are written as they are in memory.
    LODGE_RETURN_IF_ERROR(file.Write(t.data, static_cast<size_t>(numel) * sizeof(float)));
  }
  return file.Commit();
}

}  // namespace lodge::bundle
