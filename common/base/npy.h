// Reading and writing NumPy .npy files (format versions 1.0-3.0 read, 1.0 written).
//
// Supported dtypes: <f4 <f8 <i8 <i4 |u1 |b1 (little-endian). Fortran-order files are read
// and returned in C order (NpyArray is always row-major); big-endian or other dtypes are
// rejected with a Status naming the file. Used for golden test data,
// motion files ((T, 139) float32) and feature files ((T, 35) float32).
#ifndef LODGE_COMMON_BASE_NPY_H_
#define LODGE_COMMON_BASE_NPY_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "common/base/status.h"

namespace lodge {

enum class NpyDtype { kFloat32, kFloat64, kInt64, kInt32, kUint8, kBool };

// "<f4", "<f8", ...
const char* NpyDtypeDescr(NpyDtype dtype);
size_t NpyDtypeSize(NpyDtype dtype);

// An n-dimensional array as stored in a .npy file: raw little-endian bytes, row-major.
struct NpyArray {
  NpyDtype dtype = NpyDtype::kFloat32;
  std::vector<int64_t> shape;
  std::vector<uint8_t> bytes;

  int64_t num_elements() const;
  // Typed views; LODGE_CHECK that T matches dtype.
  template <typename T>
  const T* data() const;
  template <typename T>
  T* data();
  // Element values converted to float / double (any numeric dtype).
  std::vector<float> ToFloat() const;
  std::vector<double> ToDouble() const;
  // "(2, 104, 139)".
  std::string ShapeString() const;
};

StatusOr<NpyArray> ReadNpy(const std::string& path);
StatusOr<NpyArray> ParseNpy(const uint8_t* data, size_t size, const std::string& name_for_errors);

// Serialises to .npy bytes (version 1.0 header, 64-byte aligned).
std::vector<uint8_t> SerializeNpy(const NpyArray& array);
// Writes atomically (temp file + rename); errors name the path (disk full, permission).
Status WriteNpy(const std::string& path, const NpyArray& array);

// Convenience constructors.
NpyArray MakeNpyFloat32(std::vector<int64_t> shape, const float* values);
NpyArray MakeNpyFloat64(std::vector<int64_t> shape, const double* values);
NpyArray MakeNpyInt64(std::vector<int64_t> shape, const int64_t* values);

}  // namespace lodge

#endif  // LODGE_COMMON_BASE_NPY_H_
