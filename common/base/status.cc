#include "common/base/status.h"

#include <cerrno>
#include <cstring>

namespace lodge {

std::string_view StatusCodeName(StatusCode code) {
  switch (code) {
    case StatusCode::kOk:
      return "OK";
    case StatusCode::kCancelled:
      return "CANCELLED";
    case StatusCode::kUnknown:
      return "UNKNOWN";
    case StatusCode::kInvalidArgument:
      return "INVALID_ARGUMENT";
    case StatusCode::kDeadlineExceeded:
      return "DEADLINE_EXCEEDED";
    case StatusCode::kNotFound:
      return "NOT_FOUND";
    case StatusCode::kAlreadyExists:
      return "ALREADY_EXISTS";
    case StatusCode::kPermissionDenied:
      return "PERMISSION_DENIED";
    case StatusCode::kResourceExhausted:
      return "RESOURCE_EXHAUSTED";
    case StatusCode::kFailedPrecondition:
      return "FAILED_PRECONDITION";
    case StatusCode::kAborted:
      return "ABORTED";
    case StatusCode::kOutOfRange:
      return "OUT_OF_RANGE";
    case StatusCode::kUnimplemented:
      return "UNIMPLEMENTED";
    case StatusCode::kInternal:
      return "INTERNAL";
    case StatusCode::kUnavailable:
      return "UNAVAILABLE";
    case StatusCode::kDataLoss:
      return "DATA_LOSS";
    case StatusCode::kUnauthenticated:
      return "UNAUTHENTICATED";
  }
  return "UNKNOWN";
}

Status::Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {
  if (code_ == StatusCode::kOk) message_.clear();
}

std::string Status::ToString() const {
  if (ok()) return "OK";
  std::string out(StatusCodeName(code_));
  out += ": ";
  out += message_;
  return out;
}

Status Status::WithContext(std::string_view context) const {
  if (ok()) return *this;
  std::string msg(context);
  msg += ": ";
  msg += message_;
  return Status(code_, std::move(msg));
}

#define LODGE_DEFINE_ERROR_(Name, Code) \
  Status Name(std::string message) { return Status(StatusCode::Code, std::move(message)); }
LODGE_DEFINE_ERROR_(CancelledError, kCancelled)
LODGE_DEFINE_ERROR_(UnknownError, kUnknown)
LODGE_DEFINE_ERROR_(InvalidArgumentError, kInvalidArgument)
LODGE_DEFINE_ERROR_(DeadlineExceededError, kDeadlineExceeded)
LODGE_DEFINE_ERROR_(NotFoundError, kNotFound)
LODGE_DEFINE_ERROR_(AlreadyExistsError, kAlreadyExists)
LODGE_DEFINE_ERROR_(PermissionDeniedError, kPermissionDenied)
LODGE_DEFINE_ERROR_(ResourceExhaustedError, kResourceExhausted)
LODGE_DEFINE_ERROR_(FailedPreconditionError, kFailedPrecondition)
LODGE_DEFINE_ERROR_(AbortedError, kAborted)
LODGE_DEFINE_ERROR_(OutOfRangeError, kOutOfRange)
LODGE_DEFINE_ERROR_(UnimplementedError, kUnimplemented)
LODGE_DEFINE_ERROR_(InternalError, kInternal)
LODGE_DEFINE_ERROR_(UnavailableError, kUnavailable)
LODGE_DEFINE_ERROR_(DataLossError, kDataLoss)
LODGE_DEFINE_ERROR_(UnauthenticatedError, kUnauthenticated)
#undef LODGE_DEFINE_ERROR_

Status ErrnoToStatus(int err, std::string_view what) {
  std::string msg(what);
  msg += ": ";
  msg += std::strerror(err);
  switch (err) {
    case ENOENT:
    case ENOTDIR:
      return NotFoundError(std::move(msg));
    case EACCES:
    case EPERM:
    case EROFS:
      return PermissionDeniedError(std::move(msg));
    case ENOSPC:
    case EDQUOT:
    case EFBIG:
      return ResourceExhaustedError(std::move(msg));
    case EEXIST:
      return AlreadyExistsError(std::move(msg));
    case EINVAL:
    case EISDIR:
      return InvalidArgumentError(std::move(msg));
    default:
      return InternalError(std::move(msg));
  }
}

}  // namespace lodge
