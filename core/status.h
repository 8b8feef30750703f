// Errors as values. No exception crosses rigcast's public API: every fallible
// call returns a Status or an Expected<T> whose message names the file, the
// place (offset, line, field) and what was expected versus found.
//
// A message about a caller's option (a member of a library call's options struct) names it as
// `option 'name'`, never as a command-line flag: only the CLI knows flags, and it shows
// `option 'frame_rate'` as `--frame-rate` (cli/command.h, flag_names).
#pragma once

#include <cassert>
#include <string>
#include <utility>
#include <variant>

namespace rigcast {

enum class StatusCode {
  kOk = 0,
  kInvalidInput,  // the input is malformed or unsupported (CLI exit code 2)
  kIoError,       // a file could not be opened, read or written (exit code 2)
  kInternal,      // a bug or resource failure inside rigcast (exit code 1)
};

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status Ok() { return {}; }
  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status InvalidInput(std::string message) {
  return {StatusCode::kInvalidInput, std::move(message)};
}
inline Status IoError(std::string message) { return {StatusCode::kIoError, std::move(message)}; }
inline Status Internal(std::string message) { return {StatusCode::kInternal, std::move(message)}; }

// A value or the Status that explains why there is none (std::expected is C++23).
template <typename T>
class [[nodiscard]] Expected {
 public:
  Expected(T value) : v_(std::move(value)) {}        // NOLINT: implicit by design
  Expected(Status status) : v_(std::move(status)) {  // NOLINT: implicit by design
    assert(!std::get<Status>(v_).ok() && "Expected built from an OK status");
  }

  bool ok() const { return std::holds_alternative<T>(v_); }
  explicit operator bool() const { return ok(); }
  const Status& status() const {
    static const Status kOk;
    return ok() ? kOk : std::get<Status>(v_);
  }
  T& value() & { return std::get<T>(v_); }
  const T& value() const& { return std::get<T>(v_); }
  T&& value() && { return std::get<T>(std::move(v_)); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

 private:
  std::variant<T, Status> v_;
};

}  // namespace rigcast

// Propagates a non-OK Status from an expression returning Status.
#define RIGCAST_RETURN_IF_ERROR(expr)        \
  do {                                       \
    ::rigcast::Status rigcast_s_ = (expr);   \
    if (!rigcast_s_.ok()) return rigcast_s_; \
  } while (0)
