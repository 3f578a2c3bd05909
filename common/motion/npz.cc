#include "common/motion/npz.h"

#include <zip.h>

#include <memory>

#include "common/base/file_util.h"

namespace lodge::motion {
namespace {

Status ZipError(const std::string& path, const std::string& what, zip_error_t* err) {
  return InternalError(path + ": " + what + ": " + zip_error_strerror(err));
}

}  // namespace

Status WriteNpz(const std::string& path,
                const std::vector<std::pair<std::string, NpyArray>>& members) {
  // Serialised members must outlive zip_close (libzip reads them then).
  std::vector<std::vector<uint8_t>> blobs;
  blobs.reserve(members.size());
  for (const auto& m : members) blobs.push_back(SerializeNpy(m.second));

  zip_error_t err;
  zip_error_init(&err);
  zip_source_t* buffer = zip_source_buffer_create(nullptr, 0, 0, &err);
  if (!buffer) return ZipError(path, "creating the in-memory archive", &err);
  zip_t* za = zip_open_from_source(buffer, ZIP_TRUNCATE, &err);
  if (!za) {
    zip_source_free(buffer);
    return ZipError(path, "opening the in-memory archive", &err);
  }
  zip_source_keep(buffer);  // keep the bytes after zip_close
  std::unique_ptr<zip_source_t, void (*)(zip_source_t*)> hold(buffer, zip_source_free);
  for (size_t i = 0; i < members.size(); ++i) {
    zip_source_t* src = zip_source_buffer(za, blobs[i].data(), blobs[i].size(), 0);
    const std::string name = members[i].first + ".npy";
    if (!src || zip_file_add(za, name.c_str(), src, ZIP_FL_ENC_UTF_8 | ZIP_FL_OVERWRITE) < 0) {
      if (src) zip_source_free(src);
      const Status s = InternalError(path + ": adding " + name + ": " + zip_strerror(za));
      zip_discard(za);
      return s;
    }
  }
  if (zip_close(za) < 0) {
    const Status s = InternalError(path + ": finishing the archive: " + zip_strerror(za));
    zip_discard(za);
    return s;
  }
  if (zip_source_open(buffer) < 0) return InternalError(path + ": reading back the archive");
  zip_source_seek(buffer, 0, SEEK_END);
  const zip_int64_t size = zip_source_tell(buffer);
  zip_source_seek(buffer, 0, SEEK_SET);
  std::vector<uint8_t> bytes(size > 0 ? size : 0);
  const zip_int64_t got = size > 0 ? zip_source_read(buffer, bytes.data(), size) : 0;
  zip_source_close(buffer);
  if (got != size) return InternalError(path + ": reading back the archive");
  return WriteFileAtomically(path, bytes.data(), bytes.size());
}

}  // namespace lodge::motion
