#include "common/transport/status_convert.h"

#include <string>

#include "common/base/utf8.h"

namespace lodge::transport {

static_assert(static_cast<int>(StatusCode::kUnauthenticated) == v1::UNAUTHENTICATED);
static_assert(static_cast<int>(StatusCode::kDataLoss) == v1::DATA_LOSS);
static_assert(static_cast<int>(StatusCode::kCancelled) == v1::CANCELLED);
static_assert(v1::ErrorCode_MAX == static_cast<int>(StatusCode::kUnauthenticated));

void StatusToProto(const Status& status, v1::Error* out) {
  out->set_code(static_cast<v1::ErrorCode>(static_cast<int>(status.code())));
  // A message may quote untrusted bytes (a file header, a path); the field must be UTF-8.
  out->set_message(ToValidUtf8(status.message()));
}

v1::Error StatusToProto(const Status& status) {
  v1::Error e;
  StatusToProto(status, &e);
  return e;
}

Status StatusFromProto(const v1::Error& error) {
  const int code = static_cast<int>(error.code());
  if (code == 0) return OkStatus();
  if (code < 0 || code > v1::ErrorCode_MAX) {
    return UnknownError("error code " + std::to_string(code) + " from peer: " + error.message());
  }
  return Status(static_cast<StatusCode>(code), error.message());
}

}  // namespace lodge::transport
