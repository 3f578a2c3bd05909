#include "common/motion_export/npz.h"

#include <zip.h>

#include <memory>

#include "common/base/file_util.h"

namespace lodge::motion {
namespace {

Status ZipError(const std::string& path, const std::string& what, zip_error_t* err) {
  return InternalError(path + ": " + what + ": " + zip_error_strerror(err));
}

}  // namespace

std::vector<uint8_t> SerializeNpyUnicodeScalar(const std::string& text) {
  // NPY format 1.0: magic, version, little-endian u16 header length, the header dict padded
  // with spaces to a multiple of 64 bytes in all and ending in '\n', then the data.
  constexpr char kMagic[] = "\x93NUMPY\x01\x00";
  constexpr size_t kPreamble = 10;  // magic 6 + version 2 + header length 2
  constexpr size_t kAlign = 64;
  std::string header =
      "{'descr': '<U" + std::to_string(text.size()) + "', 'fortran_order': False, 'shape': (), }";
  const size_t total = (kPreamble + header.size() + 1 + kAlign - 1) / kAlign * kAlign;
  header.append(total - kPreamble - header.size() - 1, ' ');
  header += '\n';
  std::vector<uint8_t> out(kMagic, kMagic + 8);
  out.push_back(static_cast<uint8_t>(header.size() & 0xff));
  out.push_back(static_cast<uint8_t>(header.size() >> 8));
  out.insert(out.end(), header.begin(), header.end());
  for (const char c : text) {
    const uint8_t utf32le[4] = {static_cast<uint8_t>(c), 0, 0, 0};
    out.insert(out.end(), utf32le, utf32le + 4);
  }
  return out;
}

Status WriteNpz(const std::string& path,
                const std::vector<std::pair<std::string, NpyArray>>& members) {
  std::vector<std::pair<std::string, std::vector<uint8_t>>> serialized;
  serialized.reserve(members.size());
  for (const auto& m : members) serialized.emplace_back(m.first, SerializeNpy(m.second));
  return WriteNpzSerialized(path, serialized);
}

Status WriteNpzSerialized(
    const std::string& path,
    const std::vector<std::pair<std::string, std::vector<uint8_t>>>& members) {
  // The serialised members (held by the caller) outlive zip_close, when libzip reads them.
  std::vector<const std::vector<uint8_t>*> blobs;
  for (const auto& m : members) blobs.push_back(&m.second);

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
    zip_source_t* src = zip_source_buffer(za, blobs[i]->data(), blobs[i]->size(), 0);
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
