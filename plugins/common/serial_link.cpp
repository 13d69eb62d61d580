// SPDX-License-Identifier: Apache-2.0
#include "common/serial_link.hpp"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

#include <fcntl.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

namespace furrow::serial {

namespace {

speed_t baud_constant(int baud) {
  switch (baud) {
    case 1200: return B1200;
    case 2400: return B2400;
    case 4800: return B4800;
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    default: return B0;
  }
}

class PosixSerial : public SerialLink {
 public:
  explicit PosixSerial(int fd, std::string device) : fd_(fd), device_(std::move(device)) {}
  ~PosixSerial() override {
    if (fd_ >= 0) ::close(fd_);
  }
  bool write(const std::vector<std::uint8_t>& bytes) override { return put(bytes, true); }
  WriteStatus try_write(const std::vector<std::uint8_t>& bytes) override {
    if (!put(bytes, false)) return would_block_ ? WriteStatus::kWouldBlock : WriteStatus::kFailed;
    return WriteStatus::kOk;
  }
  long queued_bytes() const override {
    int n = 0;
    if (::ioctl(fd_, TIOCOUTQ, &n) != 0) return -1;
    return n;
  }
  bool discard_output() override { return ::tcflush(fd_, TCOFLUSH) == 0; }
  long read(std::uint8_t* buffer, std::size_t size) override {
    for (;;) {
      const ssize_t n = ::read(fd_, buffer, size);
      if (n >= 0) return static_cast<long>(n);
      if (errno == EINTR) continue;
      if (errno == EAGAIN || errno == EWOULDBLOCK) return 0;
      error_ = "read from '" + device_ + "' failed: " + std::strerror(errno);
      return -1;
    }
  }
  const std::string& last_error() const override { return error_; }

 private:
  // `wait_first`: wait (up to ~50 ms) for room for the first byte too; otherwise a full buffer
  // before the first byte is would_block_ and nothing is written.
  bool put(const std::vector<std::uint8_t>& bytes, bool wait_first) {
    would_block_ = false;
    std::size_t done = 0;
    int stalls = 0;
    while (done < bytes.size()) {
      const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
      if (n > 0) {
        done += static_cast<std::size_t>(n);
      } else if (n < 0 && errno == EINTR) {
        continue;
      } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK) && done == 0 && !wait_first) {
        would_block_ = true;
        error_ = "write to '" + device_ + "' would block: the output buffer is full";
        return false;
      } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK) && ++stalls < 50) {
        ::usleep(1000);  // non-blocking port with a full buffer: wait at most ~50 ms per frame
      } else {
        error_ = "write to '" + device_ + "' failed: " + (n < 0 ? std::strerror(errno) : "stalled");
        return false;
      }
    }
    return true;
  }

  int fd_;
  std::string device_;
  std::string error_;
  bool would_block_ = false;
};

class FileSink : public SerialLink {
 public:
  explicit FileSink(std::string path) : path_(std::move(path)), out_(path_, std::ios::binary) {}
  bool ok() const { return static_cast<bool>(out_); }
  bool write(const std::vector<std::uint8_t>& bytes) override {
    out_.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    out_.flush();
    if (!out_) {
      error_ = "write to '" + path_ + "' failed";
      return false;
    }
    return true;
  }
  const std::string& last_error() const override { return error_; }

 private:
  std::string path_;
  std::ofstream out_;
  std::string error_;
};

}  // namespace

bool is_supported_baud(int baud) { return baud_constant(baud) != B0; }

const char* supported_bauds() {
  return "1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200, 230400";
}

std::unique_ptr<SerialLink> open_serial_port(const std::string& device, int baud, std::string* error) {
  const speed_t speed = baud_constant(baud);
  if (speed == B0) {
    if (error) *error = "unsupported baud rate " + std::to_string(baud);
    return nullptr;
  }
  const int fd = ::open(device.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    if (error) *error = "cannot open serial port '" + device + "': " + std::strerror(errno);
    return nullptr;
  }
  termios tio{};
  if (::tcgetattr(fd, &tio) != 0) {
    if (error) *error = "'" + device + "' is not a serial port: " + std::strerror(errno);
    ::close(fd);
    return nullptr;
  }
  ::cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | CRTSCTS);
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  ::cfsetispeed(&tio, speed);
  ::cfsetospeed(&tio, speed);
  if (::tcsetattr(fd, TCSANOW, &tio) != 0) {
    if (error) *error = "cannot configure serial port '" + device + "': " + std::strerror(errno);
    ::close(fd);
    return nullptr;
  }
  // Frames an earlier (killed) user of the port left unsent must never reach the vehicle late,
  // and replies addressed to it are not ours.
  ::tcflush(fd, TCIOFLUSH);
  return std::make_unique<PosixSerial>(fd, device);
}

std::unique_ptr<SerialLink> open_dry_run_file(const std::string& path, std::string* error) {
  // The file usually goes under a run's ${out}, which may not exist yet.
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  auto sink = std::make_unique<FileSink>(path);
  if (!sink->ok()) {
    if (error) *error = "cannot write dry-run file '" + path + "'";
    return nullptr;
  }
  return sink;
}

}  // namespace furrow::serial
