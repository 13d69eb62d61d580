// SPDX-License-Identifier: Apache-2.0
#include "io/wire.hpp"

#include <algorithm>
#include <cstring>
#include <functional>

#include "furrow/messages.hpp"

namespace furrow::io::wire {
namespace {

constexpr char kFrameMagic[4] = {'F', 'R', 'W', 'F'};
constexpr char kSyncMagic[4] = {'F', 'R', 'W', 'T'};

// Appends little-endian fields to a byte string, whatever the host's byte order.
class Writer {
 public:
  explicit Writer(std::string& out) : out_(out) {}
  void u8(std::uint8_t v) { out_.push_back(static_cast<char>(v)); }
  void u16(std::uint16_t v) { le(v, 2); }
  void u32(std::uint32_t v) { le(v, 4); }
  void u64(std::uint64_t v) { le(v, 8); }
  void i32(std::int32_t v) { u32(static_cast<std::uint32_t>(v)); }
  void i64(std::int64_t v) { u64(static_cast<std::uint64_t>(v)); }
  void f64(double v) {
    std::uint64_t b;
    std::memcpy(&b, &v, 8);
    u64(b);
  }
  void f32(float v) {
    std::uint32_t b;
    std::memcpy(&b, &v, 4);
    u32(b);
  }
  void boolean(bool v) { u8(v ? 1 : 0); }
  void str(const std::string& s) {
    u32(static_cast<std::uint32_t>(s.size()));
    out_.append(s);
  }
  void bytes(const void* p, std::size_t n) { out_.append(static_cast<const char*>(p), n); }
  std::size_t size() const { return out_.size(); }
  std::string& buffer() { return out_; }

 private:
  void le(std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) out_.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
  }
  std::string& out_;
};

// Reads little-endian fields with bounds checks: once anything is short or invalid, ok() is false
// and every further read returns zeros.
class Reader {
 public:
  Reader(const void* data, std::size_t size, const WireLimits& limits = {})
      : p_(static_cast<const unsigned char*>(data)), n_(size), limits_(limits) {}
  const WireLimits& limits() const { return limits_; }
  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  std::size_t left() const { return ok() ? n_ - pos_ : 0; }
  void fail(std::string why) {
    if (error_.empty()) error_ = std::move(why) + " at byte " + std::to_string(pos_);
  }
  std::uint8_t u8() { return static_cast<std::uint8_t>(le(1)); }
  std::uint16_t u16() { return static_cast<std::uint16_t>(le(2)); }
  std::uint32_t u32() { return static_cast<std::uint32_t>(le(4)); }
  std::uint64_t u64() { return le(8); }
  std::int32_t i32() { return static_cast<std::int32_t>(u32()); }
  std::int64_t i64() { return static_cast<std::int64_t>(u64()); }
  double f64() {
    const std::uint64_t b = u64();
    double v;
    std::memcpy(&v, &b, 8);
    return v;
  }
  float f32() {
    const std::uint32_t b = u32();
    float v;
    std::memcpy(&v, &b, 4);
    return v;
  }
  bool boolean() {
    const std::uint8_t v = u8();
    if (v > 1) fail("boolean byte " + std::to_string(v));
    return v == 1;
  }
  std::string str() {
    const std::uint32_t len = u32();
    if (len > limits_.max_string) fail("string of " + std::to_string(len) + " bytes");
    if (!take(len)) return {};
    return std::string(reinterpret_cast<const char*>(p_ + pos_ - len), len);
  }
  const unsigned char* bytes(std::size_t n) { return take(n) ? p_ + pos_ - n : nullptr; }

 private:
  bool take(std::size_t n) {
    if (!ok()) return false;
    if (n > n_ - pos_) {
      fail("truncated: " + std::to_string(n) + " bytes wanted, " + std::to_string(n_ - pos_) +
           " left");
      return false;
    }
    pos_ += n;
    return true;
  }
  std::uint64_t le(int n) {
    if (!take(static_cast<std::size_t>(n))) return 0;
    std::uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= static_cast<std::uint64_t>(p_[pos_ - n + i]) << (8 * i);
    return v;
  }
  const unsigned char* p_;
  std::size_t n_;
  WireLimits limits_;
  std::size_t pos_ = 0;
  std::string error_;
};

// The largest encoding of each field within the limits: the same field lists as Writer and
// Reader (below), so max_frame_size() can never drift from the codec.
struct Sizer {
  const WireLimits& limits;
  std::uint64_t bytes = 0;
};

// ---- field codecs -----------------------------------------------------------------------------

template <int N>
void put(Writer& w, const Eigen::Matrix<double, N, N>& m) {
  for (int r = 0; r < N; ++r)
    for (int c = 0; c < N; ++c) w.f64(m(r, c));  // row-major
}
template <int N>
void get(Reader& r, Eigen::Matrix<double, N, N>& m) {
  for (int i = 0; i < N; ++i)
    for (int c = 0; c < N; ++c) m(i, c) = r.f64();
}

void put(Writer& w, const cv::Mat& m) {
  if (m.empty()) {
    w.i32(m.type());
    w.i32(0);
    w.i32(0);
    return;
  }
  w.i32(m.type());
  w.i32(m.rows);
  w.i32(m.cols);
  const std::size_t row = static_cast<std::size_t>(m.cols) * m.elemSize();
  if (m.isContinuous()) {
    w.bytes(m.data, row * static_cast<std::size_t>(m.rows));
  } else {
    for (int y = 0; y < m.rows; ++y) w.bytes(m.ptr(y), row);
  }
}
void get(Reader& r, cv::Mat& m) {
  const std::int32_t type = r.i32(), rows = r.i32(), cols = r.i32();
  if (!r.ok()) return;
  const int depth = CV_MAT_DEPTH(type), channels = CV_MAT_CN(type);
  if (type < 0 || type >= (CV_CN_MAX << CV_CN_SHIFT) || depth > CV_64F || channels > 4) {
    r.fail("image type " + std::to_string(type));
    return;
  }
  const WireLimits& l = r.limits();
  if (rows < 0 || cols < 0 || rows > l.max_image_side || cols > l.max_image_side ||
      static_cast<std::uint64_t>(rows) * static_cast<std::uint64_t>(cols) * CV_ELEM_SIZE(type) >
          l.max_image_bytes) {
    r.fail("image size " + std::to_string(cols) + "x" + std::to_string(rows));
    return;
  }
  if (rows == 0 || cols == 0) {
    m = cv::Mat();
    return;
  }
  const std::size_t elem = CV_ELEM_SIZE(type);
  const std::size_t n = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols) * elem;
  const unsigned char* p = r.bytes(n);
  if (!p) return;
  m.create(rows, cols, type);
  std::memcpy(m.data, p, n);
}

// One field list per message type, read and written by the same function: `fields(s, m, Tag<T>)`
// with s a Writer (m const) or a Reader (m mutable); `io` moves one field either way. The wire
// format is the order of the fields: double f64, float f32, int i32, int64 i64, bool one byte,
// string u32 length + bytes, matrices row-major f64, images as above.
template <class T>
struct Tag {};
template <class T>
void put(Writer& w, const T& m);  // the field list of T (below)
template <class T>
void get(Reader& r, T& m);

inline void io(Writer& w, double v) { w.f64(v); }
inline void io(Reader& r, double& v) { v = r.f64(); }
inline void io(Writer& w, std::int32_t v) { w.i32(v); }
inline void io(Reader& r, std::int32_t& v) { v = r.i32(); }
inline void io(Writer& w, std::int64_t v) { w.i64(v); }
inline void io(Reader& r, std::int64_t& v) { v = r.i64(); }
inline void io(Writer& w, bool v) { w.boolean(v); }
inline void io(Reader& r, bool& v) { v = r.boolean(); }
inline void io(Writer& w, const std::string& v) { w.str(v); }
inline void io(Reader& r, std::string& v) { v = r.str(); }
inline void io(Writer& w, const cv::Point2d& v) {
  w.f64(v.x);
  w.f64(v.y);
}
inline void io(Reader& r, cv::Point2d& v) {
  v.x = r.f64();
  v.y = r.f64();
}
inline void io(Sizer& s, double) { s.bytes += 8; }
inline void io(Sizer& s, std::int32_t) { s.bytes += 4; }
inline void io(Sizer& s, std::int64_t) { s.bytes += 8; }
inline void io(Sizer& s, bool) { s.bytes += 1; }
inline void io(Sizer& s, const std::string&) { s.bytes += 4 + s.limits.max_string; }
inline void io(Sizer& s, const cv::Point2d&) { s.bytes += 16; }
template <int N>
void io(Sizer& s, const Eigen::Matrix<double, N, N>&) {
  s.bytes += 8 * N * N;
}
inline void io(Sizer& s, const cv::Mat&) { s.bytes += 12 + s.limits.max_image_bytes; }
template <class V>
void io(Writer& w, const V& v) {  // matrices, images, nested messages
  put(w, v);
}
template <class V>
void io(Reader& r, V& v) {
  get(r, v);
}
template <class S, class... F>
void io_all(S& s, F&... f) {
  (io(s, f), ...);
}

template <class S, class M>
void fields(S& s, M& f, Tag<msg::ImageFrame>) {
  io_all(s, f.camera, f.index, f.image);
}
template <class S, class M>
void fields(S& s, M& p, Tag<msg::ImagePair>) {
  io_all(s, p.left, p.right);
}
template <class S, class M>
void fields(S& s, M& d, Tag<msg::GroundDisplacement>) {
  io_all(s, d.camera, d.dx, d.dy, d.dtheta, d.var_dx, d.var_dy, d.var_dtheta, d.confidence);
}
template <class S, class M>
void fields(S& s, M& m, Tag<msg::MotionIncrement>) {
  io_all(s, m.d_distance, m.d_theta, m.covariance, m.dt, m.confidence);
}
template <class S, class M>
void fields(S& s, M& t, Tag<msg::TagObservation>) {
  io_all(s, t.found, t.confidence, t.left_px, t.right_px, t.disparity, t.match_score,
         t.pan_angle);
}
template <class S, class M>
void fields(S& s, M& b, Tag<msg::RangeBearing>) {
  io_all(s, b.valid, b.range, b.bearing, b.covariance, b.station_x, b.station_y, b.station_theta,
         b.world_x, b.world_y);
}
template <class S, class M>
void fields(S& s, M& p, Tag<msg::Pose2D>) {
  io_all(s, p.x, p.y, p.theta, p.covariance, p.degraded);
}
template <class S, class M>
void fields(S& s, M& v, Tag<msg::VehicleState>) {
  io_all(s, v.x, v.y, v.theta, v.v_forward, v.v_lateral, v.yaw_rate, v.wheel_speed_left,
         v.wheel_speed_right, v.engine_speed);
}
template <class S, class M>
void fields(S& s, M& c, Tag<msg::ServoCommand>) {
  io_all(s, c.pan_angle, c.applied_pan_angle);
}
template <class S, class M>
void fields(S& s, M& a, Tag<msg::ActuatorCommand>) {
  io_all(s, a.left_clutch, a.right_clutch, a.main_clutch, a.brake, a.throttle, a.gear);
}
template <class S, class M>
void fields(S& s, M& v, Tag<msg::Scalar>) {
  io_all(s, v.value);
}

template <class V>
void io(Sizer& s, const V& v);  // nested messages (ImagePair's frames)
template <class T>
void put(Writer& w, const T& m) {
  fields(w, m, Tag<T>{});
}
template <class T>
void get(Reader& r, T& m) {
  fields(r, m, Tag<T>{});
}
template <class T>
void size_of(Sizer& s, const T& m) {
  fields(s, m, Tag<T>{});
}
template <class V>
void io(Sizer& s, const V& v) {
  size_of(s, v);
}

// Types whose decoder checks counts or ranges as it reads: written out by hand.
constexpr std::size_t kTrackBytes = 5 * 4 + 8 + 4;
// Pixel and ground flow share one layout; only the pixel field carries its image size.
void put_flow(Writer& w, const msg::FlowTracks& f, const cv::Size* image_size) {
  w.str(f.camera);
  if (image_size) {
    w.i32(image_size->width);
    w.i32(image_size->height);
  }
  w.f64(f.dt);
  w.u32(static_cast<std::uint32_t>(f.tracks.size()));
  for (const auto& t : f.tracks) {
    w.f32(t.prev.x);
    w.f32(t.prev.y);
    w.f32(t.cur.x);
    w.f32(t.cur.y);
    w.f32(t.quality);
    w.i64(t.id);
    w.i32(t.age);
  }
  w.f64(f.confidence);
}
void put(Writer& w, const msg::FlowField& f) { put_flow(w, f, &f.image_size); }
void put(Writer& w, const msg::GroundFlow& f) { put_flow(w, f, nullptr); }
void get_flow(Reader& r, msg::FlowTracks& f, cv::Size* image_size) {
  f.camera = r.str();
  if (image_size) {
    image_size->width = r.i32();
    image_size->height = r.i32();
  }
  f.dt = r.f64();
  const std::uint32_t n = r.u32();
  if (n > r.limits().max_tracks || static_cast<std::uint64_t>(n) * kTrackBytes > r.left()) {
    r.fail(std::to_string(n) + " tracks do not fit");
    return;
  }
  f.tracks.resize(n);
  for (auto& t : f.tracks) {
    t.prev.x = r.f32();
    t.prev.y = r.f32();
    t.cur.x = r.f32();
    t.cur.y = r.f32();
    t.quality = r.f32();
    t.id = r.i64();
    t.age = r.i32();
  }
  f.confidence = r.f64();
}
void get(Reader& r, msg::FlowField& f) { get_flow(r, f, &f.image_size); }
void get(Reader& r, msg::GroundFlow& f) { get_flow(r, f, nullptr); }
std::uint64_t flow_size(const Sizer& s, bool image_size) {
  return 4 + s.limits.max_string + (image_size ? 8 : 0) + 8 + 4 +
         static_cast<std::uint64_t>(s.limits.max_tracks) * kTrackBytes + 8;
}
void size_of(Sizer& s, const msg::FlowField&) { s.bytes += flow_size(s, true); }
void size_of(Sizer& s, const msg::GroundFlow&) { s.bytes += flow_size(s, false); }

void put(Writer& w, const msg::Diagnostics& d) {
  w.str(d.source);
  w.u8(static_cast<std::uint8_t>(d.level));
  w.str(d.message);
  w.u32(static_cast<std::uint32_t>(d.values.size()));
  for (const auto& [k, v] : d.values) {
    w.str(k);
    w.f64(v);
  }
}
void get(Reader& r, msg::Diagnostics& d) {
  d.source = r.str();
  const std::uint8_t level = r.u8();
  if (level > static_cast<std::uint8_t>(msg::Diagnostics::Level::kError)) r.fail("diagnostics level");
  d.level = static_cast<msg::Diagnostics::Level>(level);
  d.message = r.str();
  const std::uint32_t n = r.u32();
  if (n > r.limits().max_values || static_cast<std::uint64_t>(n) * 12 > r.left()) {
    r.fail(std::to_string(n) + " values do not fit");
  }
  for (std::uint32_t i = 0; i < n && r.ok(); ++i) {
    std::string k = r.str();
    d.values[std::move(k)] = r.f64();
  }
}
void size_of(Sizer& s, const msg::Diagnostics&) {
  const std::uint64_t str = 4 + s.limits.max_string;
  s.bytes += str + 1 + str + 4 + static_cast<std::uint64_t>(s.limits.max_values) * (str + 8);
}

// ---- the codec table --------------------------------------------------------------------------

struct Codec {
  std::string name;
  std::function<void(const Packet&, Writer&)> encode;
  std::function<bool(Reader&, Timestamp, Packet&)> decode;
  std::function<std::uint64_t(const WireLimits&)> max_payload;
};

template <class T>
Codec codec() {
  Codec c;
  c.name = std::string(message_type_name<T>());
  c.encode = [](const Packet& p, Writer& w) { put(w, p.get<T>()); };
  c.decode = [](Reader& r, Timestamp stamp, Packet& out) {
    T value;
    get(r, value);
    if (!r.ok()) return false;
    if (r.left() != 0) {
      r.fail(std::to_string(r.left()) + " trailing bytes");
      return false;
    }
    out = Packet::make<T>(stamp, std::move(value));
    return true;
  };
  c.max_payload = [](const WireLimits& limits) {
    Sizer s{limits};
    size_of(s, T{});
    return s.bytes;
  };
  return c;
}

const std::vector<Codec>& codecs() {
  static const std::vector<Codec> table = [] {
    std::vector<Codec> t = {codec<msg::ImageFrame>(),         codec<msg::ImagePair>(),
                            codec<msg::FlowField>(),          codec<msg::GroundFlow>(),
                            codec<msg::GroundDisplacement>(),
                            codec<msg::MotionIncrement>(),    codec<msg::TagObservation>(),
                            codec<msg::RangeBearing>(),       codec<msg::Pose2D>(),
                            codec<msg::VehicleState>(),       codec<msg::ServoCommand>(),
                            codec<msg::ActuatorCommand>(),    codec<msg::Diagnostics>(),
                            codec<msg::Scalar>()};
    std::sort(t.begin(), t.end(), [](const Codec& a, const Codec& b) { return a.name < b.name; });
    return t;
  }();
  return table;
}

const Codec* find(std::string_view type) {
  for (const auto& c : codecs()) {
    if (c.name == type) return &c;
  }
  return nullptr;
}

void put_header(Writer& w, const FrameHeader& h) {
  w.bytes(kFrameMagic, 4);
  w.u8(kWireVersion);
  w.u8(static_cast<std::uint8_t>(h.kind));
  w.u16(0);
  w.u64(h.session);
  w.u64(h.seq);
  w.i64(h.send_ns);
  w.i64(h.stamp);
}

bool check_magic(Reader& r, const char* magic, std::string& error) {
  const unsigned char* m = r.bytes(4);
  if (!m || std::memcmp(m, magic, 4) != 0) {
    error = m ? "bad magic (not a Furrow frame)" : r.error();
    return false;
  }
  const std::uint8_t version = r.u8();
  if (r.ok() && version != kWireVersion) {
    error = "wire version " + std::to_string(version) + ", this build reads " +
            std::to_string(kWireVersion);
    return false;
  }
  return true;
}

}  // namespace

bool has_codec(std::string_view type) { return find(type) != nullptr; }

std::uint64_t max_frame_size(std::string_view type, const WireLimits& limits) {
  const Codec* c = find(type);
  if (!c) return 0;
  return kHeaderSize + 2 + c->name.size() + 4 + c->max_payload(limits);
}

std::uint64_t max_frame_size_any(const WireLimits& limits) {
  std::uint64_t largest = kControlFrameSize;
  for (const auto& c : codecs()) largest = std::max(largest, max_frame_size(c.name, limits));
  return largest;
}

const std::vector<std::string>& codec_types() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& c : codecs()) n.push_back(c.name);
    return n;
  }();
  return names;
}

bool encode_data(const Packet& packet, const FrameHeader& header, std::string& frame,
                 std::string& error) {
  const Codec* c = find(packet.type_name());
  if (!c) {
    std::string known;
    for (const auto& n : codec_types()) known += (known.empty() ? "" : ", ") + n;
    error = "message type '" + std::string(packet.type_name()) +
            "' has no wire codec (types with one: " + known + ")";
    return false;
  }
  frame.clear();
  Writer w(frame);
  FrameHeader h = header;
  h.kind = FrameKind::kData;
  h.stamp = packet.stamp();
  put_header(w, h);
  w.u16(static_cast<std::uint16_t>(c->name.size()));
  w.bytes(c->name.data(), c->name.size());
  const std::size_t len_at = w.size();
  w.u32(0);  // payload length, patched below
  c->encode(packet, w);
  const std::uint32_t len = static_cast<std::uint32_t>(w.size() - len_at - 4);
  for (int i = 0; i < 4; ++i) frame[len_at + i] = static_cast<char>((len >> (8 * i)) & 0xff);
  return true;
}

std::string encode_control(const FrameHeader& header) {
  std::string frame;
  Writer w(frame);
  FrameHeader h = header;
  h.stamp = 0;
  put_header(w, h);
  w.u16(0);
  w.u32(0);
  return frame;
}

bool decode_frame(const void* data, std::size_t size, FrameHeader& header, Packet& packet,
                  std::string& error, const WireLimits& limits) {
  packet = Packet();
  Reader r(data, size, limits);
  if (!check_magic(r, kFrameMagic, error)) return false;
  const std::uint8_t kind = r.u8();
  r.u16();
  header.session = r.u64();
  header.seq = r.u64();
  header.send_ns = r.i64();
  header.stamp = r.i64();
  const std::uint16_t name_len = r.u16();
  if (r.ok() && name_len > kMaxTypeName) r.fail("type name of " + std::to_string(name_len) + " bytes");
  const unsigned char* name = r.bytes(name_len);
  const std::uint32_t payload_len = r.u32();
  if (!r.ok()) {
    error = r.error();
    return false;
  }
  if (kind < 1 || kind > 3) {
    error = "unknown frame kind " + std::to_string(kind);
    return false;
  }
  header.kind = static_cast<FrameKind>(kind);
  header.type.assign(reinterpret_cast<const char*>(name), name_len);
  if (payload_len != r.left()) {
    error = "payload length " + std::to_string(payload_len) + " but " + std::to_string(r.left()) +
            " bytes follow";
    return false;
  }
  if (header.kind != FrameKind::kData) return true;
  const Codec* c = find(header.type);
  if (!c) {
    error = "unknown message type '" + header.type + "'";
    return false;
  }
  if (!c->decode(r, header.stamp, packet)) {
    error = header.type + " payload: " + r.error();
    return false;
  }
  return true;
}

std::string encode_sync_request(std::int64_t t1) {
  std::string s;
  Writer w(s);
  w.bytes(kSyncMagic, 4);
  w.u8(kWireVersion);
  w.i64(t1);
  return s;
}

std::string encode_sync_reply(std::int64_t t1, std::int64_t t2, std::int64_t t3) {
  std::string s = encode_sync_request(t1);
  Writer w(s);
  w.i64(t2);
  w.i64(t3);
  return s;
}

bool decode_sync_request(const void* data, std::size_t size, std::int64_t& t1) {
  Reader r(data, size);
  std::string error;
  if (!check_magic(r, kSyncMagic, error)) return false;
  t1 = r.i64();
  return r.ok() && r.left() == 0;
}

bool decode_sync_reply(const void* data, std::size_t size, std::int64_t& t1, std::int64_t& t2,
                       std::int64_t& t3) {
  Reader r(data, size);
  std::string error;
  if (!check_magic(r, kSyncMagic, error)) return false;
  t1 = r.i64();
  t2 = r.i64();
  t3 = r.i64();
  return r.ok() && r.left() == 0;
}

void ClockSync::add(std::int64_t t1, std::int64_t t2, std::int64_t t3, std::int64_t t4) {
  Sample s;
  // t1, t2 and t3 come from the peer's reply: a sample whose arithmetic leaves int64 is garbage
  // (and the overflow itself undefined), not a sample.
  std::int64_t up, back, round, turn;
  if (__builtin_sub_overflow(t2, t1, &up) || __builtin_sub_overflow(t3, t4, &back) ||
      __builtin_add_overflow(up, back, &s.offset) || __builtin_sub_overflow(t4, t1, &round) ||
      __builtin_sub_overflow(t3, t2, &turn) || __builtin_sub_overflow(round, turn, &s.delay)) {
    return;
  }
  s.offset /= 2;
  if (s.delay < 0) return;  // impossible unless a clock jumped: ignore
  samples_.push_back(s);
  if (samples_.size() > window_) samples_.erase(samples_.begin());
  ++total_;
  // Once per reply (not per packet): the first of the smallest delays, as std::min_element gives.
  best_ = samples_.empty() ? Sample{0, 0}
                           : *std::min_element(samples_.begin(), samples_.end(),
                                               [](const Sample& a, const Sample& b) {
                                                 return a.delay < b.delay;
                                               });
}

}  // namespace furrow::io::wire
