// Reading files written by torch.save (torch >= 1.6 zip format): the archive holds
// `<stem>/data.pkl` (the pickled object), `<stem>/data/<key>` (one raw little-endian record per
// storage) and `<stem>/version`; <stem> is whatever the writer chose (the file name without
// extension for torch 1.13), found as the one `*/data.pkl` entry, never hard-coded.
//
// The archive is read with libzip (CRC and consistency checks on, so corrupted or truncated
// files are DataLoss errors naming the file and record); the pickle with the restricted
// unpickler of pickle.h. Tensors are materialised as contiguous row-major float32 copies that
// honour storage_offset, size and stride, so views into shared storages (e.g. `DanceDecoder.*`
// and `diffusion.model.*`, or the shared `rotary.freqs` buffers) come out right. Storage
// records are read lazily, once each, and only for tensors that are asked for.
//
// Thread-safety: a TorchFile is not thread-safe (libzip handle, storage cache).
#ifndef LODGE_COMMON_CONVERT_TORCH_FILE_H_
#define LODGE_COMMON_CONVERT_TORCH_FILE_H_

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/convert/pickle.h"

struct zip;  // libzip's archive handle (zip_t)

namespace lodge::bundle {

class TorchFile {
 public:
  // Opens the archive and unpickles data.pkl. NotFound if the file does not exist, DataLoss
  // (naming the file) if it is not a torch.save zip archive or the pickle is malformed.
  static StatusOr<std::unique_ptr<TorchFile>> Open(const std::string& path);
  ~TorchFile();
  TorchFile(const TorchFile&) = delete;
  TorchFile& operator=(const TorchFile&) = delete;

  const std::string& path() const { return path_; }
  const std::string& stem() const { return stem_; }
  const pickle::Value& root() const { return *root_; }

  // The tensor's values as float32, row-major. `name` is used in errors. Requires a
  // FloatStorage; checks that the view lies inside its storage and that the record has
  // numel * 4 bytes.
  StatusOr<std::vector<float>> ReadFloat32(const pickle::TensorRef& tensor,
                                           const std::string& name);

 private:
  TorchFile() = default;
  StatusOr<const std::vector<uint8_t>*> Storage(const pickle::StorageRef& storage,
                                                const std::string& name);
  StatusOr<std::vector<uint8_t>> ReadRecord(const std::string& record) const;

  std::string path_;
  std::string stem_;
  ::zip* zip_ = nullptr;
  pickle::ValuePtr root_;
  std::map<std::string, std::vector<uint8_t>> storages_;
};

}  // namespace lodge::bundle

#endif  // LODGE_COMMON_CONVERT_TORCH_FILE_H_
