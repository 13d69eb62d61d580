#pragma once
// A byte sink for command frames: a raw POSIX serial port (termios, 8N1, no flow control) or a
// plain file (dry run). Shared by stereo.servo_tracker (Maestro frames) and actuation.sink
// (actuator frames over the XBee link, which in transparent mode is a serial line).
//
// No framework types. Thread safety: one link per thread; write() and last_error() mutate state.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace furrow::serial {

// write() never throws; on failure it returns false and last_error() says why (naming the device
// or file). A failed port stays failed: callers drop it and open a new one.
class SerialLink {
 public:
  virtual ~SerialLink() = default;
  virtual bool write(const std::vector<std::uint8_t>& bytes) = 0;
  virtual const std::string& last_error() const = 0;
};

// Opens `device` raw at `baud` (one of the standard rates 1200..230400), non-blocking; a write
// waits at most ~50 ms for room in the output buffer. nullptr and `error` on failure (missing
// device, not a terminal, unsupported baud).
std::unique_ptr<SerialLink> open_serial_port(const std::string& device, int baud,
                                             std::string* error);
// Writes every frame to `path` (created/truncated), flushed after each write.
std::unique_ptr<SerialLink> open_dry_run_file(const std::string& path, std::string* error);
bool is_supported_baud(int baud);
// "1200, 2400, ..., 230400", for error messages.
const char* supported_bauds();

}  // namespace furrow::serial
