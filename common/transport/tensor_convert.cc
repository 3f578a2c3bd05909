#include "common/transport/tensor_convert.h"

#include <bit>
#include <cmath>
#include <cstring>

namespace lodge::transport {

static_assert(std::endian::native == std::endian::little, "the wire format is little-endian");

namespace {
std::string ShapeText(const google::protobuf::RepeatedField<int64_t>& shape) {
  std::string s = "(";
  for (int i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + ")";
}
std::string ShapeText(const std::vector<int64_t>& shape) {
  std::string s = "(";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + ")";
}
}  // namespace

void TensorToProto(const float* data, const std::vector<int64_t>& shape, v1::Tensor* out) {
  out->clear_shape();
  int64_t n = 1;
  for (int64_t d : shape) {
    out->add_shape(d);
    n *= d;
  }
  out->set_data(reinterpret_cast<const char*>(data), static_cast<size_t>(n) * sizeof(float));
}

StatusOr<std::vector<float>> TensorFromProto(const v1::Tensor& t,
                                             const std::vector<int64_t>& expected_shape,
                                             const std::string& what) {
  bool shape_ok = static_cast<size_t>(t.shape_size()) == expected_shape.size();
  int64_t n = 1;
  for (int i = 0; shape_ok && i < t.shape_size(); ++i) {
    const int64_t d = t.shape(i);
    if (d < 0 || d > (int64_t{1} << 31) ||
        (expected_shape[static_cast<size_t>(i)] >= 0 &&
         d != expected_shape[static_cast<size_t>(i)])) {
      shape_ok = false;
    }
    n *= d;
  }
  if (!shape_ok) {
    return InvalidArgumentError("tensor " + what + " has shape " + ShapeText(t.shape()) +
                                ", expected " + ShapeText(expected_shape));
  }
  if (t.data().size() != static_cast<size_t>(n) * sizeof(float)) {
    return InvalidArgumentError("tensor " + what + " of shape " + ShapeText(t.shape()) + " has " +
                                std::to_string(t.data().size()) + " data bytes, expected " +
                                std::to_string(n * 4));
  }
  std::vector<float> values(static_cast<size_t>(n));
  if (n > 0) std::memcpy(values.data(), t.data().data(), t.data().size());
  return values;
}

bool AllFinite(const std::vector<float>& values) {
  for (float v : values) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

}  // namespace lodge::transport
