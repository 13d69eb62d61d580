// SPDX-License-Identifier: Apache-2.0
#include "actuation/frame.hpp"

#include <algorithm>
#include <cmath>

namespace furrow::actuation {

const char* to_string(Reason r) {
  switch (r) {
    case Reason::kNone:
      return "none";
    case Reason::kNoCommand:
      return "no_command";
    case Reason::kWatchdog:
      return "watchdog";
    case Reason::kDegradedPose:
      return "degraded_pose";
    case Reason::kInvalidCommand:
      return "invalid_command";
    case Reason::kLinkLost:
      return "link_lost";
    case Reason::kShutdown:
      return "shutdown";
    case Reason::kLineStalled:
      return "line_stalled";
  }
  return "unknown";
}

const char* to_string(ReceiverReason r) {
  switch (r) {
    case ReceiverReason::kDriving:
      return "driving";
    case ReceiverReason::kNoFrame:
      return "no_frame";
    case ReceiverReason::kExpired:
      return "expired";
    case ReceiverReason::kStale:
      return "stale";
    case ReceiverReason::kSettling:
      return "settling";
    case ReceiverReason::kSenderSafe:
      return "sender_safe";
  }
  return "unknown";
}

std::uint16_t crc16_ccitt(const std::uint8_t* data, std::size_t size, std::uint16_t crc) {
  for (std::size_t i = 0; i < size; ++i) {
    crc = static_cast<std::uint16_t>(crc ^ (static_cast<std::uint16_t>(data[i]) << 8));
    for (int b = 0; b < 8; ++b) {
      crc = (crc & 0x8000) ? static_cast<std::uint16_t>((crc << 1) ^ 0x1021)
                           : static_cast<std::uint16_t>(crc << 1);
    }
  }
  return crc;
}

namespace {

constexpr std::uint8_t kCommandHeader = kVersion << 4 | kTypeCommand;  // 0x21
constexpr std::uint8_t kAckHeader = kVersion << 4 | kTypeAck;          // 0x22

std::uint16_t to_fixed(double v) {
  if (std::isnan(v)) v = 0.0;
  return static_cast<std::uint16_t>(std::lround(std::clamp(v, 0.0, 1.0) * kScale));
}
void put16(std::vector<std::uint8_t>& b, std::uint16_t v) {
  b.push_back(static_cast<std::uint8_t>(v & 0xFF));
  b.push_back(static_cast<std::uint8_t>(v >> 8));
}
void put32(std::vector<std::uint8_t>& b, std::uint32_t v) {
  put16(b, static_cast<std::uint16_t>(v & 0xFFFF));
  put16(b, static_cast<std::uint16_t>(v >> 16));
}
std::uint16_t get16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
std::uint32_t get32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(get16(p)) | (static_cast<std::uint32_t>(get16(p + 2)) << 16);
}
void put_crc(std::vector<std::uint8_t>& b) { put16(b, crc16_ccitt(b.data() + 1, b.size() - 1)); }

// Bytes of a complete command frame at `p` (header and CRC already checked) -> frame; false when
// a field is out of range.
bool parse_command(const std::uint8_t* p, Frame* f) {
  const std::uint8_t* q = p + kHeaderSize;
  f->seq = get16(q);
  f->session = get16(q + 2);
  f->tx_ms = get32(q + 4);
  f->validity_ms = get16(q + 8);
  if (f->session == 0 || f->validity_ms == 0 || f->validity_ms > kMaxValidityMs) return false;
  double* fields[5] = {&f->command.left_clutch, &f->command.right_clutch, &f->command.main_clutch,
                       &f->command.brake, &f->command.throttle};
  for (int i = 0; i < 5; ++i) {
    const std::uint16_t v = get16(q + 10 + 2 * i);
    if (v > kScale) return false;
    *fields[i] = static_cast<double>(v) / kScale;
  }
  f->command.gear = static_cast<std::int8_t>(q[20]);
  f->flags = q[21];
  if ((f->flags & ~flag::kKnown) != 0) return false;
  if (q[22] > kMaxReason) return false;
  f->reason = static_cast<Reason>(q[22]);
  return true;
}

bool parse_ack(const std::uint8_t* p, Ack* a) {
  const std::uint8_t* q = p + kHeaderSize;
  a->seq = get16(q);
  a->session = get16(q + 2);
  if (a->session == 0 || (q[4] & ~1u) != 0 || q[5] > kMaxReceiverReason) return false;
  a->safe = (q[4] & 1u) != 0;
  a->reason = static_cast<ReceiverReason>(q[5]);
  return true;
}

// The hunting decoder shared by both frame kinds: `header` is byte 1, `payload` byte 2.
template <class T, class Parse>
std::vector<T> decode(std::vector<std::uint8_t>& buf, DecoderStats& stats, const std::uint8_t* data,
                      std::size_t size, std::uint8_t header, std::size_t payload, Parse parse) {
  const std::size_t frame_size = kHeaderSize + payload + 2;
  std::vector<T> out;
  buf.insert(buf.end(), data, data + size);
  std::size_t pos = 0;  // first byte not yet consumed
  while (pos < buf.size()) {
    if (buf[pos] != kStartByte) {
      const auto next =
          std::find(buf.begin() + static_cast<std::ptrdiff_t>(pos), buf.end(), kStartByte);
      const auto to = static_cast<std::size_t>(next - buf.begin());
      stats.skipped_bytes += static_cast<std::int64_t>(to - pos);
      pos = to;
      continue;
    }
    const std::size_t avail = buf.size() - pos;
    const std::uint8_t* p = buf.data() + pos;
    // Check the header as soon as its bytes are there, so a wrong one does not wait for a frame.
    const bool bad_header = (avail > 1 && p[1] != header) || (avail > 2 && p[2] != payload);
    if (bad_header) {
      ++stats.bad_frames;
      ++pos;  // resynchronise after this start byte
      continue;
    }
    if (avail < frame_size) break;  // wait for the rest
    const std::uint16_t crc = crc16_ccitt(p + 1, frame_size - 3);
    if (crc != get16(p + frame_size - 2)) {
      ++stats.crc_errors;
      ++pos;
      continue;
    }
    T f;
    if (!parse(p, &f)) {
      ++stats.bad_frames;
      ++pos;
      continue;
    }
    ++stats.frames;
    out.push_back(f);
    pos += frame_size;
  }
  buf.erase(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(pos));
  return out;
}

}  // namespace

std::vector<std::uint8_t> encode_frame(const Frame& f) {
  std::vector<std::uint8_t> b;
  b.reserve(kFrameSize);
  b.push_back(kStartByte);
  b.push_back(kCommandHeader);
  b.push_back(static_cast<std::uint8_t>(kPayloadSize));
  put16(b, f.seq);
  put16(b, f.session == 0 ? 1 : f.session);
  put32(b, f.tx_ms);
  put16(b, std::clamp<std::uint16_t>(f.validity_ms, 1, kMaxValidityMs));
  for (double v : {f.command.left_clutch, f.command.right_clutch, f.command.main_clutch,
                   f.command.brake, f.command.throttle}) {
    put16(b, to_fixed(v));
  }
  b.push_back(
      static_cast<std::uint8_t>(static_cast<std::int8_t>(std::clamp(f.command.gear, -128, 127))));
  b.push_back(static_cast<std::uint8_t>(f.flags & flag::kKnown));
  b.push_back(static_cast<std::uint8_t>(f.reason));
  put_crc(b);
  return b;
}

std::vector<std::uint8_t> encode_ack(const Ack& a) {
  std::vector<std::uint8_t> b;
  b.reserve(kAckSize);
  b.push_back(kStartByte);
  b.push_back(kAckHeader);
  b.push_back(static_cast<std::uint8_t>(kAckPayloadSize));
  put16(b, a.seq);
  put16(b, a.session == 0 ? 1 : a.session);
  b.push_back(a.safe ? 1 : 0);
  b.push_back(static_cast<std::uint8_t>(a.reason));
  put_crc(b);
  return b;
}

bool is_valid_command(const Command& c, int min_gear, int max_gear, std::string* why) {
  const std::pair<const char*, double> fields[] = {{"left_clutch", c.left_clutch},
                                                   {"right_clutch", c.right_clutch},
                                                   {"main_clutch", c.main_clutch},
                                                   {"brake", c.brake},
                                                   {"throttle", c.throttle}};
  for (const auto& [name, v] : fields) {
    if (!std::isfinite(v) || v < 0.0 || v > 1.0) {
      if (why) *why = std::string(name) + " = " + std::to_string(v) + " is outside [0, 1]";
      return false;
    }
  }
  if (c.gear < min_gear || c.gear > max_gear) {
    if (why) {
      *why = "gear " + std::to_string(c.gear) + " is outside [" + std::to_string(min_gear) + ", " +
             std::to_string(max_gear) + "]";
    }
    return false;
  }
  return true;
}

namespace {
// Byte 1, byte 2 and the field parser of each frame kind.
template <class T>
struct Kind;
template <>
struct Kind<Frame> {
  static constexpr std::uint8_t kHeader = kCommandHeader;
  static constexpr std::size_t kPayload = kPayloadSize;
  static bool parse(const std::uint8_t* p, Frame* f) { return parse_command(p, f); }
};
template <>
struct Kind<Ack> {
  static constexpr std::uint8_t kHeader = kAckHeader;
  static constexpr std::size_t kPayload = kAckPayloadSize;
  static bool parse(const std::uint8_t* p, Ack* a) { return parse_ack(p, a); }
};
}  // namespace

template <class T>
std::vector<T> StreamDecoder<T>::push(const std::uint8_t* data, std::size_t size) {
  return decode<T>(buf_, stats_, data, size, Kind<T>::kHeader, Kind<T>::kPayload, Kind<T>::parse);
}

template class StreamDecoder<Frame>;
template class StreamDecoder<Ack>;

}  // namespace furrow::actuation
