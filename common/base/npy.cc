#include "common/base/npy.h"

#include <cstring>
#include <fstream>
#include <iterator>

#include "common/base/file_util.h"

namespace lodge {
namespace {

constexpr char kMagic[] = "\x93NUMPY";
constexpr size_t kMagicSize = 6;

struct DtypeInfo {
  NpyDtype dtype;
  const char* descr;
  size_t size;
};
constexpr DtypeInfo kDtypes[] = {
    {NpyDtype::kFloat32, "<f4", 4}, {NpyDtype::kFloat64, "<f8", 8}, {NpyDtype::kInt64, "<i8", 8},
    {NpyDtype::kInt32, "<i4", 4},   {NpyDtype::kUint8, "|u1", 1},   {NpyDtype::kBool, "|b1", 1},
};

// Extracts the value text after 'key': in a Python dict literal header.
bool FindValue(const std::string& header, const std::string& key, std::string* value) {
  const std::string needle = "'" + key + "'";
  size_t p = header.find(needle);
  if (p == std::string::npos) return false;
  p = header.find(':', p + needle.size());
  if (p == std::string::npos) return false;
  ++p;
  while (p < header.size() && header[p] == ' ') ++p;
  size_t end = p;
  if (p < header.size() && header[p] == '(') {
    end = header.find(')', p);
    if (end == std::string::npos) return false;
    ++end;
  } else if (p < header.size() && header[p] == '\'') {
    end = header.find('\'', p + 1);
    if (end == std::string::npos) return false;
    ++end;
  } else {
    while (end < header.size() && header[end] != ',' && header[end] != '}') ++end;
  }
  *value = header.substr(p, end - p);
  return true;
}

}  // namespace

const char* NpyDtypeDescr(NpyDtype dtype) {
  for (const auto& d : kDtypes)
    if (d.dtype == dtype) return d.descr;
  return "?";
}

size_t NpyDtypeSize(NpyDtype dtype) {
  for (const auto& d : kDtypes)
    if (d.dtype == dtype) return d.size;
  return 0;
}

int64_t NpyArray::num_elements() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

template <typename T>
static constexpr NpyDtype DtypeOf() {
  if constexpr (std::is_same_v<T, float>)
    return NpyDtype::kFloat32;
  else if constexpr (std::is_same_v<T, double>)
    return NpyDtype::kFloat64;
  else if constexpr (std::is_same_v<T, int64_t>)
    return NpyDtype::kInt64;
  else if constexpr (std::is_same_v<T, int32_t>)
    return NpyDtype::kInt32;
  else if constexpr (std::is_same_v<T, uint8_t>)
    return NpyDtype::kUint8;
  else if constexpr (std::is_same_v<T, bool>)
    return NpyDtype::kBool;
}

template <typename T>
const T* NpyArray::data() const {
  LODGE_CHECK(
      dtype == DtypeOf<T>() || (dtype == NpyDtype::kBool && DtypeOf<T>() == NpyDtype::kUint8),
      "npy dtype %s does not match the requested type", NpyDtypeDescr(dtype));
  return reinterpret_cast<const T*>(bytes.data());
}
template <typename T>
T* NpyArray::data() {
  return const_cast<T*>(static_cast<const NpyArray*>(this)->data<T>());
}
template const float* NpyArray::data<float>() const;
template const double* NpyArray::data<double>() const;
template const int64_t* NpyArray::data<int64_t>() const;
template const int32_t* NpyArray::data<int32_t>() const;
template const uint8_t* NpyArray::data<uint8_t>() const;
template float* NpyArray::data<float>();
template double* NpyArray::data<double>();
template int64_t* NpyArray::data<int64_t>();
template int32_t* NpyArray::data<int32_t>();
template uint8_t* NpyArray::data<uint8_t>();

template <typename Out>
static std::vector<Out> Convert(const NpyArray& a) {
  const int64_t n = a.num_elements();
  std::vector<Out> out(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) {
    switch (a.dtype) {
      case NpyDtype::kFloat32:
        out[i] = static_cast<Out>(a.data<float>()[i]);
        break;
      case NpyDtype::kFloat64:
        out[i] = static_cast<Out>(a.data<double>()[i]);
        break;
      case NpyDtype::kInt64:
        out[i] = static_cast<Out>(a.data<int64_t>()[i]);
        break;
      case NpyDtype::kInt32:
        out[i] = static_cast<Out>(a.data<int32_t>()[i]);
        break;
      case NpyDtype::kUint8:
      case NpyDtype::kBool:
        out[i] = static_cast<Out>(a.bytes[i]);
        break;
    }
  }
  return out;
}
std::vector<float> NpyArray::ToFloat() const { return Convert<float>(*this); }
std::vector<double> NpyArray::ToDouble() const { return Convert<double>(*this); }

std::string NpyArray::ShapeString() const {
  std::string s = "(";
  for (size_t i = 0; i < shape.size(); ++i) {
    if (i) s += ", ";
    s += std::to_string(shape[i]);
  }
  if (shape.size() == 1) s += ",";
  return s + ")";
}

namespace {

// Copies a column-major (Fortran-order) array of `shape` into row-major `out`: walks the C
// order with a multi-index, advancing the Fortran offset by the axis strides.
void FortranToCOrder(const uint8_t* in, const std::vector<int64_t>& shape, size_t elem,
                     uint8_t* out) {
  const size_t rank = shape.size();
  std::vector<int64_t> fstride(rank), index(rank, 0);
  int64_t n = 1;
  for (size_t k = 0; k < rank; ++k) {
    fstride[k] = n;
    n *= shape[k];
  }
  int64_t offset = 0;
  for (int64_t c = 0; c < n; ++c) {
    std::memcpy(out + static_cast<size_t>(c) * elem, in + static_cast<size_t>(offset) * elem, elem);
    for (size_t k = rank; k-- > 0;) {  // increment the multi-index, last axis fastest
      offset += fstride[k];
      if (++index[k] < shape[k]) break;
      offset -= fstride[k] * shape[k];
      index[k] = 0;
    }
  }
}

}  // namespace

StatusOr<NpyArray> ParseNpy(const uint8_t* data, size_t size, const std::string& name) {
  if (size < kMagicSize + 4 || std::memcmp(data, kMagic, kMagicSize) != 0)
    return DataLossError(name + ": not a .npy file (bad magic)");
  const int major = data[6];
  size_t header_len, header_start;
  if (major == 1) {
    header_len = data[8] | (data[9] << 8);
    header_start = 10;
  } else if (major == 2 || major == 3) {
    if (size < 12) return DataLossError(name + ": truncated .npy header");
    header_len = static_cast<size_t>(data[8]) | (static_cast<size_t>(data[9]) << 8) |
                 (static_cast<size_t>(data[10]) << 16) | (static_cast<size_t>(data[11]) << 24);
    header_start = 12;
  } else {
    return DataLossError(name + ": unsupported .npy version " + std::to_string(major));
  }
  if (header_start + header_len > size) return DataLossError(name + ": truncated .npy header");
  const std::string header(reinterpret_cast<const char*>(data + header_start), header_len);

  NpyArray out;
  std::string descr, fortran, shape;
  if (!FindValue(header, "descr", &descr) || !FindValue(header, "fortran_order", &fortran) ||
      !FindValue(header, "shape", &shape))
    return DataLossError(name + ": malformed .npy header: " + header);
  if (descr.size() >= 2) descr = descr.substr(1, descr.size() - 2);
  bool known = false;
  for (const auto& d : kDtypes) {
    if (descr == d.descr ||
        (d.size == 1 && descr.size() == 3 && descr.substr(1) == std::string(d.descr).substr(1))) {
      out.dtype = d.dtype;
      known = true;
    }
  }
  if (!known) return InvalidArgumentError(name + ": unsupported .npy dtype '" + descr + "'");
  if (fortran != "False" && fortran != "True")
    return DataLossError(name + ": malformed .npy fortran_order " + fortran);
  // shape "(a, b, )"
  if (shape.size() < 2 || shape.front() != '(' || shape.back() != ')')
    return DataLossError(name + ": malformed .npy shape '" + shape + "'");
  std::string inner = shape.substr(1, shape.size() - 2);
  size_t p = 0;
  int64_t count = 1;  // elements so far; checked for overflow (hostile headers)
  while (p < inner.size()) {
    while (p < inner.size() && (inner[p] == ' ' || inner[p] == ',')) ++p;
    if (p >= inner.size()) break;
    size_t q = p;
    while (q < inner.size() && inner[q] >= '0' && inner[q] <= '9') ++q;
    if (q == p) return DataLossError(name + ": malformed .npy shape " + shape);
    // At most 18 digits always fits int64_t (std::stoll would throw beyond).
    constexpr size_t kMaxDimDigits = 18;
    if (q - p > kMaxDimDigits)
      return DataLossError(name + ": .npy shape " + shape + " is too large");
    const int64_t dim = std::stoll(inner.substr(p, q - p));
    if (__builtin_mul_overflow(count, dim, &count))
      return DataLossError(name + ": .npy shape " + shape + " is too large");
    out.shape.push_back(dim);
    p = q;
  }
  const size_t payload = header_start + header_len;
  uint64_t need = 0;
  if (__builtin_mul_overflow(static_cast<uint64_t>(count), NpyDtypeSize(out.dtype), &need))
    return DataLossError(name + ": .npy shape " + shape + " is too large");
  if (size - payload < need)
    return DataLossError(name + ": truncated .npy data (" + std::to_string(size - payload) +
                         " bytes, shape " + out.ShapeString() + " needs " + std::to_string(need) +
                         ")");
  if (fortran == "True" && out.shape.size() > 1) {
    out.bytes.resize(need);
    FortranToCOrder(data + payload, out.shape, NpyDtypeSize(out.dtype), out.bytes.data());
  } else {
    out.bytes.assign(data + payload, data + payload + need);  // C order (or <= 1-d: the same)
  }
  return out;
}

StatusOr<NpyArray> ReadNpy(const std::string& path) {
  LODGE_ASSIGN_OR_RETURN(std::vector<uint8_t> bytes, ReadFileBytes(path));
  return ParseNpy(bytes.data(), bytes.size(), path);
}

std::vector<uint8_t> SerializeNpy(const NpyArray& array) {
  std::string header = "{'descr': '";
  header += NpyDtypeDescr(array.dtype);
  header += "', 'fortran_order': False, 'shape': " + array.ShapeString() + ", }";
  const size_t unpadded = kMagicSize + 4 + header.size() + 1;
  header.append((64 - unpadded % 64) % 64, ' ');
  header += '\n';
  const size_t preamble = kMagicSize + 4;
  std::vector<uint8_t> out(preamble + header.size() + array.bytes.size());
  std::memcpy(out.data(), kMagic, kMagicSize);
  out[6] = 1;  // format version 1.0
  out[7] = 0;
  out[8] = static_cast<uint8_t>(header.size() & 0xff);
  out[9] = static_cast<uint8_t>(header.size() >> 8);
  std::memcpy(out.data() + preamble, header.data(), header.size());
  if (!array.bytes.empty())
    std::memcpy(out.data() + preamble + header.size(), array.bytes.data(), array.bytes.size());
  return out;
}

Status WriteNpy(const std::string& path, const NpyArray& array) {
  const std::vector<uint8_t> bytes = SerializeNpy(array);
  return WriteFileAtomically(path, bytes.data(), bytes.size());
}

template <typename T>
static NpyArray Make(NpyDtype dtype, std::vector<int64_t> shape, const T* values) {
  NpyArray a;
  a.dtype = dtype;
  a.shape = std::move(shape);
  const size_t n = static_cast<size_t>(a.num_elements()) * sizeof(T);
  a.bytes.resize(n);
  if (n) std::memcpy(a.bytes.data(), values, n);
  return a;
}
NpyArray MakeNpyFloat32(std::vector<int64_t> shape, const float* v) {
  return Make(NpyDtype::kFloat32, std::move(shape), v);
}
NpyArray MakeNpyFloat64(std::vector<int64_t> shape, const double* v) {
  return Make(NpyDtype::kFloat64, std::move(shape), v);
}
NpyArray MakeNpyInt64(std::vector<int64_t> shape, const int64_t* v) {
  return Make(NpyDtype::kInt64, std::move(shape), v);
}

}  // namespace lodge
