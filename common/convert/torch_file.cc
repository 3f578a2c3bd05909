#include "common/convert/torch_file.h"

#include <zip.h>

#include <cstring>
#include <filesystem>

namespace lodge::bundle {
namespace {

std::string ZipErrorString(int code) {
  zip_error_t e;
  zip_error_init_with_code(&e, code);
  std::string s = zip_error_strerror(&e);
  zip_error_fini(&e);
  return s;
}

constexpr uint64_t kMaxPickleBytes = 1ull << 30;  // data.pkl of a real checkpoint is ~1 MB

}  // namespace

TorchFile::~TorchFile() {
  if (zip_) zip_discard(zip_);
}

StatusOr<std::unique_ptr<TorchFile>> TorchFile::Open(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return NotFoundError(path + ": no such file");
  if (std::filesystem::is_directory(path, ec)) {
    return InvalidArgumentError(path + " is a directory, not a checkpoint file");
  }
  std::unique_ptr<TorchFile> f(new TorchFile());
  f->path_ = path;
  int err = 0;
  f->zip_ = zip_open(path.c_str(), ZIP_RDONLY | ZIP_CHECKCONS, &err);
  if (!f->zip_) {
    return DataLossError(path + ": not a torch.save zip archive (" + ZipErrorString(err) +
                         "; truncated, corrupted or a different format)");
  }
  const zip_int64_t n = zip_get_num_entries(f->zip_, 0);
  std::string pkl;
  for (zip_int64_t i = 0; i < n; ++i) {
    const char* name = zip_get_name(f->zip_, static_cast<zip_uint64_t>(i), 0);
    if (!name) continue;
    const std::string s = name;
    const size_t slash = s.find('/');
    if (slash != std::string::npos && s.substr(slash) == "/data.pkl") {
      if (!pkl.empty()) return DataLossError(path + ": archive holds more than one data.pkl");
      pkl = s;
      f->stem_ = s.substr(0, slash);
    }
  }
  if (pkl.empty()) {
    return DataLossError(path +
                         ": zip archive without <stem>/data.pkl: not written by "
                         "torch.save");
  }
  LODGE_ASSIGN_OR_RETURN(std::vector<uint8_t> bytes, f->ReadRecord(pkl));
  LODGE_ASSIGN_OR_RETURN(f->root_,
                         pickle::Unpickle(bytes.data(), bytes.size(), path + " (" + pkl + ")"));
  return f;
}

StatusOr<std::vector<uint8_t>> TorchFile::ReadRecord(const std::string& record) const {
  const zip_int64_t index = zip_name_locate(zip_, record.c_str(), 0);
  if (index < 0) return DataLossError(path_ + ": archive record " + record + " is missing");
  zip_stat_t st;
  zip_stat_init(&st);
  if (zip_stat_index(zip_, static_cast<zip_uint64_t>(index), 0, &st) != 0 ||
      !(st.valid & ZIP_STAT_SIZE)) {
    return DataLossError(path_ + ": cannot stat archive record " + record);
  }
  if (st.size > kMaxPickleBytes * 64) {
    return DataLossError(path_ + ": archive record " + record + " is implausibly large");
  }
  zip_file_t* file = zip_fopen_index(zip_, static_cast<zip_uint64_t>(index), 0);
  if (!file) {
    return DataLossError(path_ + ": cannot open archive record " + record + ": " +
                         zip_strerror(zip_));
  }
  std::vector<uint8_t> out(static_cast<size_t>(st.size));
  zip_uint64_t done = 0;
  while (done < st.size) {
    const zip_int64_t got = zip_fread(file, out.data() + done, st.size - done);
    if (got < 0) {
      const std::string why = zip_file_strerror(file);
      zip_fclose(file);
      return DataLossError(path_ + ": archive record " + record + " is corrupted: " + why);
    }
    if (got == 0) break;
    done += static_cast<zip_uint64_t>(got);
  }
  // Reading once more at the end lets libzip verify the CRC.
  uint8_t extra = 0;
  const zip_int64_t tail = zip_fread(file, &extra, 1);
  const std::string why = tail < 0 ? zip_file_strerror(file) : "";
  zip_fclose(file);
  if (tail < 0) {
    return DataLossError(path_ + ": archive record " + record + " is corrupted: " + why);
  }
  if (done != st.size || tail > 0) {
    return DataLossError(path_ + ": archive record " + record + " has the wrong length");
  }
  return out;
}

StatusOr<const std::vector<uint8_t>*> TorchFile::Storage(const pickle::StorageRef& storage,
                                                         const std::string& name) {
  const auto it = storages_.find(storage.key);
  if (it != storages_.end()) return &it->second;
  LODGE_ASSIGN_OR_RETURN(std::vector<uint8_t> bytes, ReadRecord(stem_ + "/data/" + storage.key));
  uint64_t expected = 0;
  if (__builtin_mul_overflow(static_cast<uint64_t>(storage.numel), uint64_t{4}, &expected) ||
      bytes.size() != expected) {
    return DataLossError(path_ + ": storage " + storage.key + " of tensor '" + name + "' has " +
                         std::to_string(bytes.size()) + " bytes, expected " +
                         std::to_string(storage.numel) + " float32 values");
  }
  return &storages_.emplace(storage.key, std::move(bytes)).first->second;
}

StatusOr<std::vector<float>> TorchFile::ReadFloat32(const pickle::TensorRef& t,
                                                    const std::string& name) {
  if (!t.storage) return DataLossError(path_ + ": tensor '" + name + "' has no storage");
  if (t.storage->type != "FloatStorage") {
    return InvalidArgumentError(path_ + ": tensor '" + name + "' is " + t.storage->type +
                                ", expected float32 (FloatStorage)");
  }
  // Bounds: offset + sum((size_i - 1) * stride_i) < numel, all with overflow checks.
  uint64_t numel = 1;
  uint64_t last = static_cast<uint64_t>(t.storage_offset);
  bool bad = t.storage_offset < 0;
  for (size_t i = 0; i < t.size.size() && !bad; ++i) {
    if (t.size[i] < 0 || t.stride[i] < 0) {
      bad = true;
      break;
    }
    uint64_t span = 0;
    bad = __builtin_mul_overflow(static_cast<uint64_t>(t.size[i]), numel, &numel) ||
          (t.size[i] > 0 && (__builtin_mul_overflow(static_cast<uint64_t>(t.size[i] - 1),
                                                    static_cast<uint64_t>(t.stride[i]), &span) ||
                             __builtin_add_overflow(last, span, &last)));
  }
  if (bad || (numel > 0 && last >= static_cast<uint64_t>(t.storage->numel))) {
    return DataLossError(path_ + ": tensor '" + name + "' lies outside its storage " +
                         t.storage->key + " (" + std::to_string(t.storage->numel) + " elements)");
  }
  LODGE_ASSIGN_OR_RETURN(const std::vector<uint8_t>* bytes, Storage(*t.storage, name));
  std::vector<float> out(static_cast<size_t>(numel));
  if (numel == 0) return out;
  const auto* base = bytes->data();
  const size_t rank = t.size.size();
  // Row-major walk over the view; the innermost dimension is copied in one go when contiguous.
  std::vector<int64_t> index(rank, 0);
  const int64_t inner = rank ? t.size[rank - 1] : 1;
  const int64_t inner_stride = rank ? t.stride[rank - 1] : 1;
  size_t o = 0;
  while (o < out.size()) {
    int64_t offset = t.storage_offset;
    for (size_t d = 0; d + 1 < rank; ++d) offset += index[d] * t.stride[d];
    if (inner_stride == 1) {
      std::memcpy(&out[o], base + 4 * offset, 4 * static_cast<size_t>(inner));
    } else {
      for (int64_t k = 0; k < inner; ++k) {
        std::memcpy(&out[o + k], base + 4 * (offset + k * inner_stride), 4);
      }
    }
    o += static_cast<size_t>(inner);
    for (size_t d = rank > 0 ? rank - 1 : 0; d-- > 0;) {  // odometer over the outer dims
      if (++index[d] < t.size[d]) break;
      index[d] = 0;
    }
  }
  return out;
}

}  // namespace lodge::bundle
