// SPDX-License-Identifier: Apache-2.0
#pragma once
// Status: the result of a node lifecycle call or a framework operation that can fail in an
// expected way (bad config, I/O, a node failing). Programmer errors are preconditions instead.
#include <memory>
#include <string>
#include <utility>

namespace furrow {

class Status {
 public:
  enum class Code { kOk, kError, kEndOfStream };

  Status() = default;
  static Status ok() { return Status(); }
  static Status error(std::string message) { return Status(Code::kError, std::move(message)); }
  // Returned by a source's produce() when it has nothing more to emit.
  static Status end_of_stream() { return Status(Code::kEndOfStream, {}); }

  Status(const Status& o) : code_(o.code_), message_(o.message_ ? new std::string(*o.message_) : nullptr) {}
  Status(Status&& o) noexcept = default;
  Status& operator=(const Status& o) {
    if (this != &o) {
      code_ = o.code_;
      message_.reset(o.message_ ? new std::string(*o.message_) : nullptr);
    }
    return *this;
  }
  Status& operator=(Status&& o) noexcept = default;

  bool is_ok() const { return code_ == Code::kOk; }
  bool is_error() const { return code_ == Code::kError; }
  bool is_end_of_stream() const { return code_ == Code::kEndOfStream; }
  explicit operator bool() const { return is_ok(); }
  Code code() const { return code_; }
  const std::string& message() const {
    static const std::string kEmpty;
    return message_ ? *message_ : kEmpty;
  }

 private:
  Status(Code code, std::string message)
      : code_(code), message_(message.empty() ? nullptr : new std::string(std::move(message))) {}
  Code code_ = Code::kOk;
  // Only failures carry text; an ok Status is one word plus a null pointer, cheap to return.
  std::unique_ptr<std::string> message_;
};

}  // namespace furrow
