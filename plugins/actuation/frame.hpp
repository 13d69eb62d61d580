#pragma once
// The actuator frame of the power tiller's command link (docs/actuation.md): what actuation.sink
// writes to the serial port (XBee Pro in transparent mode, thesis 3.2) and what the tractor's
// control board reads. Fixed 22 bytes, little-endian:
//
//   0  0xA5 start byte
//   1  version << 4 | type        (version 1, type 1 = actuator command)
//   2  payload length             (17)
//   3  sequence number (uint16, wraps)
//   5  left clutch   (uint16, engagement x 10000: 0 = released, 10000 = engaged)
//   7  right clutch  (uint16, same)
//   9  main clutch   (uint16, same)
//  11  brake         (uint16, 10000 = fully applied)
//  13  throttle      (uint16, 10000 = full)
//  15  gear          (int8: 0 neutral, 1..N forward, -1..-M reverse)
//  16  flags         (bit 0 SAFE, bit 1 LATCHED, bit 2 CLOSING; others 0)
//  17  reason        (Reason)
//  18  reserved      (0)
//  20  CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) over bytes 1..19, uint16 LE
//
// No framework types: the node, the tests, the decode tool and the fuzzer share this code.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "common/actuator_command.hpp"

namespace furrow::actuation {

// Same fields and the same 1 = engaged / applied convention as msg::ActuatorCommand;
// Command::safe() equals msg::ActuatorCommand::safe().
using Command = common::ActuatorCommand;

// Why the fail-safe commands the safe state. Stable wire values.
enum class Reason : std::uint8_t {
  kNone = 0,            // the frame carries the controller's command
  kNoCommand = 1,       // no valid command yet (start-up)
  kWatchdog = 2,        // no valid command for watchdog_ms
  kDegradedPose = 3,    // the pose input was flagged degraded
  kInvalidCommand = 4,  // a command with NaN, a value outside [0, 1] or an unknown gear
  kLinkLost = 5,        // a write failed; sent once the port is back
  kShutdown = 6,        // the graph is stopping (end, error elsewhere, Ctrl-C) or the node closes
};
constexpr std::uint8_t kMaxReason = 6;
const char* to_string(Reason r);

namespace flag {
constexpr std::uint8_t kSafe = 0x01;     // the fail-safe replaced the controller's command
constexpr std::uint8_t kLatched = 0x02;  // safe until fresh valid commands (docs/actuation.md)
constexpr std::uint8_t kClosing = 0x04;  // one of the last frames before the port closes
constexpr std::uint8_t kKnown = kSafe | kLatched | kClosing;
}  // namespace flag

struct Frame {
  std::uint16_t seq = 0;
  Command command;
  std::uint8_t flags = 0;
  Reason reason = Reason::kNone;
};

constexpr std::uint8_t kStartByte = 0xA5;
constexpr std::uint8_t kVersion = 1;
constexpr std::uint8_t kTypeCommand = 1;
constexpr std::size_t kPayloadSize = 17;
constexpr std::size_t kHeaderSize = 3;
constexpr std::size_t kFrameSize = kHeaderSize + kPayloadSize + 2;  // 22
constexpr int kScale = 10000;                                       // engagement 1.0 on the wire

// CRC-16/CCITT-FALSE; crc16_ccitt("123456789") = 0x29B1.
std::uint16_t crc16_ccitt(const std::uint8_t* data, std::size_t size, std::uint16_t crc = 0xFFFF);

// Engagement values are clamped to [0, 1] (NaN -> 0) and rounded to 1/10000; the gear is clamped
// to int8. Callers validate commands first (is_valid_command): the encoder never fails.
std::vector<std::uint8_t> encode_frame(const Frame& frame);

// Finite engagements in [0, 1] and min_gear <= gear <= max_gear; `why` names the bad field.
bool is_valid_command(const Command& c, int min_gear, int max_gear, std::string* why = nullptr);

struct DecoderStats {
  std::int64_t frames = 0;         // frames decoded
  std::int64_t crc_errors = 0;     // a complete frame with a bad checksum
  std::int64_t bad_frames = 0;     // start byte followed by an unknown version/type/length, or a
                                   // valid checksum over out-of-range fields
  std::int64_t skipped_bytes = 0;  // bytes dropped while hunting for a start byte
};

// Streaming decoder: feed bytes as they arrive in any chunks; complete frames come out in order.
// After garbage or a rejected frame it resynchronises on the next start byte *after* the rejected
// one, so a frame starting inside a corrupted one is still found. Holds at most one frame of
// bytes between calls.
class FrameDecoder {
 public:
  std::vector<Frame> push(const std::uint8_t* data, std::size_t size);
  std::vector<Frame> push(const std::vector<std::uint8_t>& bytes) {
    return push(bytes.data(), bytes.size());
  }
  const DecoderStats& stats() const { return stats_; }
  std::size_t buffered() const { return buf_.size(); }

 private:
  std::vector<std::uint8_t> buf_;
  DecoderStats stats_;
};

}  // namespace furrow::actuation
