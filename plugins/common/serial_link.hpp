// SPDX-License-Identifier: Apache-2.0
#pragma once
// A byte sink for command frames: a raw POSIX serial port (termios, 8N1, no flow control) or a
// plain file (dry run). Shared by stereo.servo_tracker (Maestro frames) and actuation.sink
// (actuator frames over the XBee link, which in transparent mode is a serial line, and the
// receiver's acknowledgements coming back on it).
//
// No framework types. Thread safety: one link per thread; every call may mutate state.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace furrow::serial {

enum class WriteStatus {
  kOk,          // every byte handed to the driver
  kWouldBlock,  // the output buffer is full: nothing was written (the line does not drain)
  kFailed,      // an error (last_error() says which); the link stays failed
};

// write() never throws; on failure it returns false and last_error() says why (naming the device
// or file). A failed port stays failed: callers drop it and open a new one.
class SerialLink {
 public:
  virtual ~SerialLink() = default;
  // Waits at most ~50 ms for room in the output buffer.
  virtual bool write(const std::vector<std::uint8_t>& bytes) = 0;
  // Never waits for room: kWouldBlock when not one byte fits. A frame started is finished
  // (waiting at most ~50 ms), so the line never carries half a frame followed by another.
  virtual WriteStatus try_write(const std::vector<std::uint8_t>& bytes) {
    return write(bytes) ? WriteStatus::kOk : WriteStatus::kFailed;
  }
  // Bytes written but not yet sent by the hardware (TIOCOUTQ); -1 when not known. Pseudo-
  // terminals always report 0.
  virtual long queued_bytes() const { return -1; }
  // Discards what was written but not yet sent (tcflush TCOFLUSH). False when not possible.
  virtual bool discard_output() { return false; }
  // Reads what has arrived (the return line) without waiting: bytes read, 0 if none, -1 on error.
  virtual long read(std::uint8_t* buffer, std::size_t size) {
    (void)buffer;
    (void)size;
    return 0;
  }
  virtual const std::string& last_error() const = 0;
};

// Opens `device` raw at `baud` (one of the standard rates 1200..230400), non-blocking, and
// discards whatever an earlier user left in its queues (frames of a killed process must never go
// out late). nullptr and `error` on failure (missing device, not a terminal, unsupported baud).
std::unique_ptr<SerialLink> open_serial_port(const std::string& device, int baud,
                                             std::string* error);
// Writes every frame to `path` (created/truncated), flushed after each write.
std::unique_ptr<SerialLink> open_dry_run_file(const std::string& path, std::string* error);
bool is_supported_baud(int baud);
// "1200, 2400, ..., 230400", for error messages.
const char* supported_bauds();

}  // namespace furrow::serial
