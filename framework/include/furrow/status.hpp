#pragma once
// Status: the result of a node lifecycle call or a framework operation that can fail in an
// expected way (bad config, I/O, a node failing). Programmer errors are preconditions instead.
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

  bool is_ok() const { return code_ == Code::kOk; }
  bool is_error() const { return code_ == Code::kError; }
  bool is_end_of_stream() const { return code_ == Code::kEndOfStream; }
  explicit operator bool() const { return is_ok(); }
  Code code() const { return code_; }
  const std::string& message() const { return message_; }

 private:
  Status(Code code, std::string message) : code_(code), message_(std::move(message)) {}
  Code code_ = Code::kOk;
  std::string message_;
};

}  // namespace furrow
