// SPDX-License-Identifier: Apache-2.0
#pragma once
// The frames of the power tiller's command link (docs/actuation.md): what actuation.sink writes
// to the serial port (XBee Pro in transparent mode, thesis 3.2), what the tractor's control board
// reads, and the acknowledgement the board sends back. Little-endian, CRC-16/CCITT-FALSE.
//
// Command frame, version 2 (computer -> vehicle), 28 bytes:
//   0  0xA5 start byte
//   1  version << 4 | type        0x21: version 2, type 1 = actuator command
//   2  payload length             23 (bytes 3..25)
//   3  sequence number            uint16, +1 per frame, wraps
//   5  session                    uint16, nonzero, new at every start of the sender
//   7  tx_ms                      uint32, the sender's clock when the frame was sent, ms (wraps)
//  11  validity_ms                uint16, the command may be applied until tx_ms + validity_ms
//  13  left clutch                uint16, engagement x 10000: 0 = released, 10000 = engaged
//  15  right clutch               same
//  17  main clutch                same
//  19  brake                      uint16, 10000 = fully applied
//  21  throttle                   uint16, 10000 = full
//  23  gear                       int8: 0 neutral, 1..N forward, -1..-M reverse
//  24  flags                      bit 0 SAFE, bit 1 LATCHED, bit 2 CLOSING; others 0
//  25  reason                     Reason
//  26  CRC over bytes 1..25
//
// Acknowledgement, version 2 (vehicle -> computer), 11 bytes: one per intact command frame.
//   0  0xA5, 1 0x22 (version 2, type 2), 2 payload length 6
//   3  sequence number of the command frame acknowledged
//   5  its session
//   7  receiver state: bit 0 SAFE (the vehicle applies the safe state now)
//   8  receiver reason (ReceiverReason)
//   9  CRC over bytes 1..8
//
// No framework types but the plain ActuatorCommand message (standard library only): the node, the
// reference receiver, the tools, the tests and the fuzzer share this code.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "furrow/msg/plain.hpp"

namespace furrow::actuation {

// The one actuator command type (1 = engaged / applied); Command::safe() is the safe state.
using Command = msg::ActuatorCommand;

// Why the sender commands the safe state. Stable wire values.
enum class Reason : std::uint8_t {
  kNone = 0,            // the frame carries the controller's command
  kNoCommand = 1,       // no valid command yet (start-up)
  kWatchdog = 2,        // no valid command for watchdog_ms
  kDegradedPose = 3,    // the pose input was flagged degraded
  kInvalidCommand = 4,  // a command with NaN, a value outside [0, 1] or an unknown gear
  kLinkLost = 5,        // a write failed; sent once the port is back
  kShutdown = 6,        // the graph is stopping (end, error elsewhere, Ctrl-C) or the node closes
  kLineStalled = 7,     // the line does not drain (no acknowledgement, full output queue)
};
constexpr std::uint8_t kMaxReason = 7;
const char* to_string(Reason r);

// What the receiver applies and why (the acknowledgement's reason). Stable wire values.
enum class ReceiverReason : std::uint8_t {
  kDriving = 0,     // the newest fresh frame's command, within its validity
  kNoFrame = 1,     // no command frame since the receiver started
  kExpired = 2,     // the validity of the newest command ran out: the sender went silent
  kStale = 3,       // the newest frame arrived older than its validity (it waited in a queue)
  kSettling = 4,    // a new sender session: waiting for settle_frames fresh frames in a row
  kSenderSafe = 5,  // the newest frame carries the safe state
};
constexpr std::uint8_t kMaxReceiverReason = 5;
const char* to_string(ReceiverReason r);

namespace flag {
constexpr std::uint8_t kSafe = 0x01;     // the fail-safe replaced the controller's command
constexpr std::uint8_t kLatched = 0x02;  // safe until fresh valid commands (docs/actuation.md)
constexpr std::uint8_t kClosing = 0x04;  // one of the last frames before the port closes
constexpr std::uint8_t kKnown = kSafe | kLatched | kClosing;
}  // namespace flag

struct Frame {
  std::uint16_t seq = 0;
  std::uint16_t session = 1;
  std::uint32_t tx_ms = 0;
  std::uint16_t validity_ms = 200;
  Command command;
  std::uint8_t flags = 0;
  Reason reason = Reason::kNone;
};

struct Ack {
  std::uint16_t seq = 0;
  std::uint16_t session = 0;
  bool safe = true;
  ReceiverReason reason = ReceiverReason::kNoFrame;
};

constexpr std::uint8_t kStartByte = 0xA5;
constexpr std::uint8_t kVersion = 2;
constexpr std::uint8_t kTypeCommand = 1;
constexpr std::uint8_t kTypeAck = 2;
constexpr std::size_t kHeaderSize = 3;
constexpr std::size_t kPayloadSize = 23;
constexpr std::size_t kFrameSize = kHeaderSize + kPayloadSize + 2;  // 28
constexpr std::size_t kAckPayloadSize = 6;
constexpr std::size_t kAckSize = kHeaderSize + kAckPayloadSize + 2;  // 11
constexpr int kScale = 10000;                                         // engagement 1.0 on the wire
constexpr std::uint16_t kMaxValidityMs = 60000;

// CRC-16/CCITT-FALSE; crc16_ccitt("123456789") = 0x29B1.
std::uint16_t crc16_ccitt(const std::uint8_t* data, std::size_t size, std::uint16_t crc = 0xFFFF);

// Engagement values are clamped to [0, 1] (NaN -> 0) and rounded to 1/10000; the gear is clamped
// to int8, session 0 becomes 1, validity to [1, kMaxValidityMs]. Callers validate commands first
// (is_valid_command): the encoder never fails.
std::vector<std::uint8_t> encode_frame(const Frame& frame);
std::vector<std::uint8_t> encode_ack(const Ack& ack);

// Finite engagements in [0, 1] and min_gear <= gear <= max_gear; `why` names the bad field.
bool is_valid_command(const Command& c, int min_gear, int max_gear, std::string* why = nullptr);

struct DecoderStats {
  std::int64_t frames = 0;         // frames decoded
  std::int64_t crc_errors = 0;     // a complete frame with a bad checksum
  std::int64_t bad_frames = 0;     // start byte followed by an unknown version/type/length, or a
                                   // valid checksum over out-of-range fields
  std::int64_t skipped_bytes = 0;  // bytes dropped while hunting for a start byte
};

// Streaming decoders: feed bytes as they arrive in any chunks; complete frames come out in order.
// After garbage or a rejected frame they resynchronise on the next start byte *after* the
// rejected one, so a frame starting inside a corrupted one is still found. Each holds at most one
// frame of bytes between calls. FrameDecoder takes command frames (the vehicle's side),
// AckDecoder acknowledgements (the computer's side); each rejects the other's frames.
template <class T>
class StreamDecoder {
 public:
  std::vector<T> push(const std::uint8_t* data, std::size_t size);
  std::vector<T> push(const std::vector<std::uint8_t>& bytes) {
    return push(bytes.data(), bytes.size());
  }
  const DecoderStats& stats() const { return stats_; }
  std::size_t buffered() const { return buf_.size(); }

 private:
  std::vector<std::uint8_t> buf_;
  DecoderStats stats_;
};
using FrameDecoder = StreamDecoder<Frame>;
using AckDecoder = StreamDecoder<Ack>;
extern template class StreamDecoder<Frame>;
extern template class StreamDecoder<Ack>;

}  // namespace furrow::actuation
