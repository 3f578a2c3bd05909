// lodge.v1.Tensor <-> float32 arrays (row-major, little-endian on the wire; this machine is
// little-endian, checked at compile time). Parsing checks the shape against what the caller
// expects and the byte count against the shape; errors name the tensor.
#ifndef LODGE_COMMON_TRANSPORT_TENSOR_CONVERT_H_
#define LODGE_COMMON_TRANSPORT_TENSOR_CONVERT_H_

#include <cstdint>
#include <string>
#include <vector>

#include "common/base/status.h"
#include "lodge/v1/common.pb.h"

namespace lodge::transport {

void TensorToProto(const float* data, const std::vector<int64_t>& shape, v1::Tensor* out);
// Checks `t` has exactly `expected_shape` (a -1 entry matches any size) and a data size equal
// to the shape's element count; returns the values. InvalidArgument names `what`.
StatusOr<std::vector<float>> TensorFromProto(const v1::Tensor& t,
                                             const std::vector<int64_t>& expected_shape,
                                             const std::string& what);
// True if every value is finite.
bool AllFinite(const std::vector<float>& values);

}  // namespace lodge::transport

#endif  // LODGE_COMMON_TRANSPORT_TENSOR_CONVERT_H_
