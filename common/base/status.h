// Status and StatusOr<T>: the error model at every module boundary of lodge.cpp.
//
// A Status is either OK or carries a canonical code and a message that names what failed
// (the file, tensor, flag or peer). The codes follow absl/google.rpc canonical codes one to
// one, and proto/lodge/v1/common.proto's ErrorCode mirrors them value for value, so an error
// raised in a worker reaches the client with its code intact.
//
// Expected outcomes (a file that does not exist, a malformed message) are Statuses; broken
// invariants of our own code are bugs and use LODGE_CHECK (common/base/check.h) instead.
//
// Thread safety: const methods may be called concurrently; Status is a value type.
#ifndef LODGE_COMMON_BASE_STATUS_H_
#define LODGE_COMMON_BASE_STATUS_H_

#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>

#include "common/base/check.h"

namespace lodge {

// Values equal to absl::StatusCode / google.rpc.Code. Do not renumber.
enum class StatusCode : int {
  kOk = 0,
  kCancelled = 1,  // the caller cancelled (a job cancelled by the user)
  kUnknown = 2,
  kInvalidArgument = 3,   // bad input regardless of system state (bad flag, bad shape)
  kDeadlineExceeded = 4,  // a segment or request ran past its deadline
  kNotFound = 5,          // a file, job or tensor that does not exist
  kAlreadyExists = 6,
  kPermissionDenied = 7,    // e.g. an unwritable output path, a rejected CURVE key
  kResourceExhausted = 8,   // disk full, message too large, queue full
  kFailedPrecondition = 9,  // system state is wrong (model hash mismatch, song too short)
  kAborted = 10,
  kOutOfRange = 11,  // a keyframe outside the song, a read past the end
  kUnimplemented = 12,
  kInternal = 13,
  kUnavailable = 14,  // a dead worker or coordinator; retrying may help
  kDataLoss = 15,     // corrupt or truncated file (checkpoint, bundle, audio)
  kUnauthenticated = 16,
};

// "OK", "INVALID_ARGUMENT", ... (the canonical upper-case names).
std::string_view StatusCodeName(StatusCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;  // OK
  Status(StatusCode code, std::string message);

  [[nodiscard]] bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }

  // "INVALID_ARGUMENT: message" or "OK".
  std::string ToString() const;

  // Returns a copy whose message is "<context>: <message>"; OK stays OK.
  Status WithContext(std::string_view context) const;

  friend bool operator==(const Status& a, const Status& b) {
    return a.code_ == b.code_ && a.message_ == b.message_;
  }

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status OkStatus() { return Status(); }
Status CancelledError(std::string message);
Status UnknownError(std::string message);
Status InvalidArgumentError(std::string message);
Status DeadlineExceededError(std::string message);
Status NotFoundError(std::string message);
Status AlreadyExistsError(std::string message);
Status PermissionDeniedError(std::string message);
Status ResourceExhaustedError(std::string message);
Status FailedPreconditionError(std::string message);
Status AbortedError(std::string message);
Status OutOfRangeError(std::string message);
Status UnimplementedError(std::string message);
Status InternalError(std::string message);
Status UnavailableError(std::string message);
Status DataLossError(std::string message);
Status UnauthenticatedError(std::string message);

// Maps errno (after a failed POSIX call) to a Status: ENOENT -> NotFound, EACCES ->
// PermissionDenied, ENOSPC/EDQUOT -> ResourceExhausted, others -> Internal. The message is "<what>:
// strerror".
Status ErrnoToStatus(int err, std::string_view what);

// A value or an error. Accessing value() of an error aborts with the error's message.
template <typename T>
class [[nodiscard]] StatusOr {
 public:
  StatusOr(const T& value) : value_(value) {}             // NOLINT(implicit)
  StatusOr(T&& value) : value_(std::move(value)) {}       // NOLINT(implicit)
  StatusOr(Status status) : status_(std::move(status)) {  // NOLINT(implicit)
    LODGE_CHECK(!status_.ok(), "StatusOr constructed from an OK Status without a value");
  }

  [[nodiscard]] bool ok() const { return value_.has_value(); }
  const Status& status() const { return status_; }

  const T& value() const& {
    CheckOk();
    return *value_;
  }
  T& value() & {
    CheckOk();
    return *value_;
  }
  T&& value() && {
    CheckOk();
    return std::move(*value_);
  }
  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }
  T&& operator*() && { return std::move(*this).value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }

 private:
  void CheckOk() const {
    LODGE_CHECK(value_.has_value(), "StatusOr::value() on an error: %s",
                status_.ToString().c_str());
  }
  Status status_;  // OK iff value_ is set
  std::optional<T> value_;
};

}  // namespace lodge

#define LODGE_STATUS_CONCAT_INNER_(a, b) a##b
#define LODGE_STATUS_CONCAT_(a, b) LODGE_STATUS_CONCAT_INNER_(a, b)

// Returns the Status of `expr` from the enclosing function if it is not OK.
#define LODGE_RETURN_IF_ERROR(expr)                \
  do {                                             \
    ::lodge::Status lodge_status_ = (expr);        \
    if (!lodge_status_.ok()) return lodge_status_; \
  } while (0)

// LODGE_ASSIGN_OR_RETURN(auto x, MakeX());  Declares/assigns lhs from a StatusOr or returns its
// error.
#define LODGE_ASSIGN_OR_RETURN(lhs, expr) \
  LODGE_ASSIGN_OR_RETURN_IMPL_(LODGE_STATUS_CONCAT_(lodge_statusor_, __LINE__), lhs, expr)
#define LODGE_ASSIGN_OR_RETURN_IMPL_(tmp, lhs, expr) \
  auto tmp = (expr);                                 \
  if (!tmp.ok()) return tmp.status();                \
  lhs = std::move(tmp).value()

#endif  // LODGE_COMMON_BASE_STATUS_H_
