// SPDX-License-Identifier: Apache-2.0
#pragma once
// The wire format of io.publish / io.subscribe (docs/network.md): one ZeroMQ message per frame,
// little-endian, versioned, with the message type name spelled out in every data frame.
//
//   offset size  field
//   0      4     magic "FRWF"
//   4      1     version (kWireVersion)
//   5      1     kind: 1 data, 2 heartbeat, 3 end of stream
//   6      2     reserved (0)
//   8      8     session: random per publisher open(), so a restarted publisher is recognised
//   16     8     seq: data frames 1, 2, 3, ...; heartbeat and end carry the last data seq sent
//   24     8     send time, publisher CLOCK_MONOTONIC ns (one-way clock offset bound)
//   32     8     packet stamp, int64 ns, exactly as in the graph (0 in heartbeat / end)
//   40     2     type name length n, then n bytes (data frames; 0 otherwise)
//   ..     4     payload length m, then m bytes: the message's fields, see wire.cpp
//
// Images travel as raw cv::Mat bytes (type, rows, cols, then rows*cols*elemSize bytes): lossless
// for every depth and no encoding cost on the station (docs/network.md).
// Decoding never throws or crashes: every length is checked against what is left, sizes are
// bounded (WireLimits), and anything wrong returns false with a reason (the subscriber counts
// decode_errors). max_frame_size() is the largest frame of a type within those bounds: what
// io.subscribe allows ZeroMQ to receive (ZMQ_MAXMSGSIZE), so a larger message is refused before
// it is read, never buffered whole.
//
// The clock-sync request/reply (second socket) is "FRWT", version, then i64 t1 (request) or
// i64 t1, t2, t3 (reply): NTP's four timestamps, see ClockSync.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "furrow/clock.hpp"  // furrow::monotonic_ns: send_ns, heartbeats, clock sync
#include "furrow/packet.hpp"

namespace furrow::io::wire {

constexpr std::uint8_t kWireVersion = 1;
constexpr std::size_t kHeaderSize = 40;
constexpr std::size_t kMaxTypeName = 256;

enum class FrameKind : std::uint8_t { kData = 1, kHeartbeat = 2, kEnd = 3 };

// What a frame may carry; decode_frame() rejects anything beyond, max_frame_size() is computed
// from the same numbers.
struct WireLimits {
  std::uint32_t max_string = 4096;  // bytes of one string: camera ids, diagnostics text and keys
  std::int32_t max_image_side = 1 << 15;  // rows or cols
  // rows x cols x element size of one image: a 1920x1080 frame of 4 channels of 8 bits.
  std::uint64_t max_image_bytes = 1920ull * 1080ull * 4ull;
  std::uint32_t max_tracks = 1u << 16;  // FlowField tracks
  std::uint32_t max_values = 256;   // Diagnostics values
};

struct FrameHeader {
  FrameKind kind = FrameKind::kData;
  std::uint64_t session = 0;
  std::uint64_t seq = 0;
  std::int64_t send_ns = 0;
  Timestamp stamp = 0;
  std::string type;  // data frames: the message type name
};

// True if `type` has a codec.
bool has_codec(std::string_view type);
// The largest data frame of `type` within `limits` (header, type name and payload); 0 for a type
// without a codec. Fixed-size types (RangeBearing: 147 bytes) have exactly one size.
std::uint64_t max_frame_size(std::string_view type, const WireLimits& limits = {});
// The largest of max_frame_size over every type with a codec (an ImagePair).
std::uint64_t max_frame_size_any(const WireLimits& limits = {});
// Heartbeat and end-of-stream frames.
constexpr std::size_t kControlFrameSize = kHeaderSize + 2 + 4;
// Clock-sync request and reply.
constexpr std::size_t kSyncRequestSize = 4 + 1 + 8;
constexpr std::size_t kSyncReplySize = kSyncRequestSize + 16;
// The message types with a codec (every type of furrow/messages.hpp), sorted.
const std::vector<std::string>& codec_types();

// A data frame for `packet`. Returns false (and says why in `error`) if its type has no codec.
bool encode_data(const Packet& packet, const FrameHeader& header, std::string& frame,
                 std::string& error);
// A heartbeat or end-of-stream frame (header.kind says which).
std::string encode_control(const FrameHeader& header);
// Parses a frame. Data frames also decode the payload into `packet` (stamped header.stamp).
// Never throws; returns false with a reason on any malformed input.
bool decode_frame(const void* data, std::size_t size, FrameHeader& header, Packet& packet,
                  std::string& error, const WireLimits& limits = {});

// Clock-sync messages.
std::string encode_sync_request(std::int64_t t1);
std::string encode_sync_reply(std::int64_t t1, std::int64_t t2, std::int64_t t3);
bool decode_sync_request(const void* data, std::size_t size, std::int64_t& t1);
bool decode_sync_reply(const void* data, std::size_t size, std::int64_t& t1, std::int64_t& t2,
                       std::int64_t& t3);

// Offset of the publisher's clock relative to the subscriber's (publisher - subscriber, ns),
// NTP-style: a request leaves at t1 (subscriber clock), is answered at t2 = t3 (publisher clock)
// and comes back at t4. offset = ((t2 - t1) + (t3 - t4)) / 2, round-trip delay
// d = (t4 - t1) - (t3 - t2). The error of one sample is at most d / 2 (exact when both legs take
// equally long); the estimate is the sample with the smallest delay among the last `window` (the
// oldest of equal ones). add() finds it, so offset_ns() / delay_ns() (read for every received
// packet) cost nothing.
class ClockSync {
 public:
  explicit ClockSync(std::size_t window = 8) : window_(window) {}
  void add(std::int64_t t1, std::int64_t t2, std::int64_t t3, std::int64_t t4);
  bool valid() const { return !samples_.empty(); }
  std::int64_t offset_ns() const { return best_.offset; }  // of the best sample; 0 if none
  std::int64_t delay_ns() const { return best_.delay; }    // its round trip (error <= delay / 2)
  std::size_t samples() const { return total_; }

 private:
  struct Sample {
    std::int64_t offset, delay;
  };
  std::size_t window_;
  std::vector<Sample> samples_;
  Sample best_{0, 0};  // min delay of samples_; {0, 0} while it is empty
  std::size_t total_ = 0;
};

}  // namespace furrow::io::wire
