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

std::uint16_t to_fixed(double v) {
  if (std::isnan(v)) v = 0.0;
  return static_cast<std::uint16_t>(std::lround(std::clamp(v, 0.0, 1.0) * kScale));
}
void put16(std::vector<std::uint8_t>& b, std::uint16_t v) {
  b.push_back(static_cast<std::uint8_t>(v & 0xFF));
  b.push_back(static_cast<std::uint8_t>(v >> 8));
}
std::uint16_t get16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}

// Bytes of a complete frame at `p` (kFrameSize of them, header already checked) -> frame;
// false when a field is out of range.
bool parse_payload(const std::uint8_t* p, Frame* f) {
  const std::uint8_t* q = p + kHeaderSize;
  f->seq = get16(q);
  double* fields[5] = {&f->command.left_clutch, &f->command.right_clutch, &f->command.main_clutch,
                       &f->command.brake, &f->command.throttle};
  for (int i = 0; i < 5; ++i) {
    const std::uint16_t v = get16(q + 2 + 2 * i);
    if (v > kScale) return false;
    *fields[i] = static_cast<double>(v) / kScale;
  }
  f->command.gear = static_cast<std::int8_t>(q[12]);
  f->flags = q[13];
  if ((f->flags & ~flag::kKnown) != 0) return false;
  if (q[14] > kMaxReason) return false;
  f->reason = static_cast<Reason>(q[14]);
  return get16(q + 15) == 0;  // reserved
}

}  // namespace

std::vector<std::uint8_t> encode_frame(const Frame& f) {
  std::vector<std::uint8_t> b;
  b.reserve(kFrameSize);
  b.push_back(kStartByte);
  b.push_back(static_cast<std::uint8_t>(kVersion << 4 | kTypeCommand));
  b.push_back(static_cast<std::uint8_t>(kPayloadSize));
  put16(b, f.seq);
  for (double v : {f.command.left_clutch, f.command.right_clutch, f.command.main_clutch,
                   f.command.brake, f.command.throttle}) {
    put16(b, to_fixed(v));
  }
  b.push_back(
      static_cast<std::uint8_t>(static_cast<std::int8_t>(std::clamp(f.command.gear, -128, 127))));
  b.push_back(static_cast<std::uint8_t>(f.flags & flag::kKnown));
  b.push_back(static_cast<std::uint8_t>(f.reason));
  put16(b, 0);
  put16(b, crc16_ccitt(b.data() + 1, b.size() - 1));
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

std::vector<Frame> FrameDecoder::push(const std::uint8_t* data, std::size_t size) {
  std::vector<Frame> out;
  buf_.insert(buf_.end(), data, data + size);
  std::size_t pos = 0;  // first byte not yet consumed
  while (pos < buf_.size()) {
    if (buf_[pos] != kStartByte) {
      const auto next =
          std::find(buf_.begin() + static_cast<std::ptrdiff_t>(pos), buf_.end(), kStartByte);
      const auto to = static_cast<std::size_t>(next - buf_.begin());
      stats_.skipped_bytes += static_cast<std::int64_t>(to - pos);
      pos = to;
      continue;
    }
    const std::size_t avail = buf_.size() - pos;
    const std::uint8_t* p = buf_.data() + pos;
    // Check the header as soon as its bytes are there, so a wrong one does not wait for a frame.
    const bool bad_header = (avail > 1 && p[1] != (kVersion << 4 | kTypeCommand)) ||
                            (avail > 2 && p[2] != kPayloadSize);
    if (bad_header) {
      ++stats_.bad_frames;
      ++pos;  // resynchronise after this start byte
      continue;
    }
    if (avail < kFrameSize) break;  // wait for the rest
    const std::uint16_t crc = crc16_ccitt(p + 1, kFrameSize - 3);
    if (crc != get16(p + kFrameSize - 2)) {
      ++stats_.crc_errors;
      ++pos;
      continue;
    }
    Frame f;
    if (!parse_payload(p, &f)) {
      ++stats_.bad_frames;
      ++pos;
      continue;
    }
    ++stats_.frames;
    out.push_back(f);
    pos += kFrameSize;
  }
  buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(pos));
  return out;
}

}  // namespace furrow::actuation
