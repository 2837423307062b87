// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Errors are values at every layer boundary. A Status costs one enum and an
// empty string on success; Result<T> carries either a value or a Status.
// Nothing in wood3d throws across a boundary: adapters that call libraries
// which throw (OpenCV, TetGen) catch there and return a Status.

#include <optional>
#include <string>
#include <utility>

namespace wood3d {

enum class ErrorCode {
  kOk = 0,
  kInvalidArgument,  // the caller passed something that can never work
  kNotFound,         // a file, device or key that is not there
  kTimeout,          // waited as long as allowed
  kIo,               // read/write failed
  kNoSpace,          // storage full
  kCorrupt,          // data present but not what it claims to be
  kDevice,           // the hardware (or its simulation) reported a fault
  kUnavailable,      // a resource exists but cannot be used now
  kCancelled,        // stopped on request
  kFailedPrecondition,  // called in the wrong state
  kInternal,         // a bug in wood3d
};

// A stable lower-case name of the code, for logs and JSON.
const char* error_code_name(ErrorCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;  // success
  Status(ErrorCode code, std::string message)
      : code_(code), message_(std::move(message)) {}

  static Status ok() { return {}; }

  bool is_ok() const { return code_ == ErrorCode::kOk; }
  explicit operator bool() const { return is_ok(); }
  ErrorCode code() const { return code_; }
  const std::string& message() const { return message_; }

  // "timeout: camera 'sim0' gave no frame within 500 ms"
  std::string to_string() const;

  // Prefix the message with context ("sections/0007.png: " + message).
  Status with_context(const std::string& context) const;

 private:
  ErrorCode code_ = ErrorCode::kOk;
  std::string message_;
};

inline Status invalid_argument(std::string m) { return {ErrorCode::kInvalidArgument, std::move(m)}; }
inline Status not_found(std::string m) { return {ErrorCode::kNotFound, std::move(m)}; }
inline Status timeout_error(std::string m) { return {ErrorCode::kTimeout, std::move(m)}; }
inline Status io_error(std::string m) { return {ErrorCode::kIo, std::move(m)}; }
inline Status device_error(std::string m) { return {ErrorCode::kDevice, std::move(m)}; }
inline Status failed_precondition(std::string m) { return {ErrorCode::kFailedPrecondition, std::move(m)}; }
inline Status internal_error(std::string m) { return {ErrorCode::kInternal, std::move(m)}; }

// Either a T or the Status that explains why there is none.
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : value_(std::move(value)) {}  // NOLINT: implicit by design
  Result(Status status) : status_(std::move(status)) {  // NOLINT
    if (status_.is_ok()) status_ = internal_error("Result built from an OK status without a value");
  }

  bool is_ok() const { return value_.has_value(); }
  explicit operator bool() const { return is_ok(); }
  const Status& status() const { return status_; }

  // Precondition: is_ok().
  T& value() & { return *value_; }
  const T& value() const& { return *value_; }
  T&& value() && { return std::move(*value_); }
  T* operator->() { return &*value_; }
  const T* operator->() const { return &*value_; }
  T& operator*() & { return *value_; }
  const T& operator*() const& { return *value_; }

 private:
  std::optional<T> value_;
  Status status_;
};

}  // namespace wood3d

// Return early from a function that returns Status (or Result<T>).
#define WOOD3D_RETURN_IF_ERROR(expr)            \
  do {                                          \
    ::wood3d::Status wood3d_status_ = (expr);   \
    if (!wood3d_status_.is_ok()) return wood3d_status_; \
  } while (0)
