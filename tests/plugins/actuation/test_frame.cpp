// Actuator frames (plugins/actuation/frame.hpp): byte layout, CRC-16/CCITT-FALSE check value,
// round trips, the streaming decoder on chunked input, garbage, truncation, every single-bit
// corruption of a frame, and fields out of range under a valid checksum.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "actuation/frame.hpp"

namespace furrow::actuation {
namespace {

using Bytes = std::vector<std::uint8_t>;

// left, right, main clutch, brake, throttle, gear
Command driving() { return Command{1.0, 0.25, 1.0, 0.0, 0.8, 3}; }

Frame frame(std::uint16_t seq, Command c, std::uint8_t flags = 0, Reason r = Reason::kNone) {
  Frame f;
  f.seq = seq;
  f.command = c;
  f.flags = flags;
  f.reason = r;
  return f;
}

void expect_same(const Frame& a, const Frame& b) {
  EXPECT_EQ(a.seq, b.seq);
  EXPECT_EQ(a.command, b.command);
  EXPECT_EQ(a.flags, b.flags);
  EXPECT_EQ(a.reason, b.reason);
}

TEST(ActuationFrame, CrcCheckValue) {
  const std::string s = "123456789";
  EXPECT_EQ(crc16_ccitt(reinterpret_cast<const std::uint8_t*>(s.data()), s.size()), 0x29B1);
}

TEST(ActuationFrame, LayoutIsByteExact) {
  const Bytes b =
      encode_frame(frame(0x0102, Command::safe(), flag::kSafe | flag::kLatched, Reason::kWatchdog));
  ASSERT_EQ(b.size(), kFrameSize);
  ASSERT_EQ(b.size(), 22u);
  const Bytes head = {0xA5, 0x11, 17, 0x02, 0x01,     // start, version 1 / type 1, length, seq LE
                      0,    0,    0,  0,    0,    0,  // left, right, main clutch released
                      0x10, 0x27,                     // brake 10000
                      0,    0,                        // throttle
                      0,                              // gear
                      0x03, 2,    0,  0};  // flags SAFE|LATCHED, reason watchdog, reserved
  EXPECT_EQ(Bytes(b.begin(), b.begin() + 20), head);
  const std::uint16_t crc = crc16_ccitt(b.data() + 1, 19);
  EXPECT_EQ(b[20], crc & 0xFF);
  EXPECT_EQ(b[21], crc >> 8);
  // Reverse gear is a signed byte; 0.25 -> 2500.
  const Bytes d = encode_frame(frame(0, [] {
    Command c = driving();
    c.gear = -1;
    return c;
  }()));
  EXPECT_EQ(d[7], 2500 & 0xFF);
  EXPECT_EQ(d[8], 2500 >> 8);
  EXPECT_EQ(d[15], 0xFF);
  // The worked example of docs/actuation.md (also
  // tests/plugins/actuation/fuzz_corpus/one_frame.bin, written by an independent Python encoder):
  // seq 7, clutches 1 / 0.25 / 1, brake 0, throttle 0.5, gear 2.
  Command ex = driving();
  ex.throttle = 0.5;
  ex.gear = 2;
  const Bytes want = {0xa5, 0x11, 0x11, 0x07, 0x00, 0x10, 0x27, 0xc4, 0x09, 0x10, 0x27,
                      0x00, 0x00, 0x88, 0x13, 0x02, 0x00, 0x00, 0x00, 0x00, 0x79, 0xa4};
  EXPECT_EQ(encode_frame(frame(7, ex)), want);
}

TEST(ActuationFrame, SafeCommandIsMainClutchOutBrakeOnSteeringClutchesOut) {
  EXPECT_EQ(Command::safe(), (Command{0.0, 0.0, 0.0, 1.0, 0.0, 0}));
}

TEST(ActuationFrame, RoundTripQuantisesTo1e4) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  FrameDecoder dec;
  for (int i = 0; i < 2000; ++i) {
    Command c;
    c.left_clutch = u(rng);
    c.right_clutch = u(rng);
    c.main_clutch = u(rng);
    c.brake = u(rng);
    c.throttle = u(rng);
    c.gear = static_cast<int>(rng() % 9) - 2;
    const Frame f =
        frame(static_cast<std::uint16_t>(65530 + i), c, static_cast<std::uint8_t>(i % 8),
              static_cast<Reason>(i % (kMaxReason + 1)));
    const auto out = dec.push(encode_frame(f));
    ASSERT_EQ(out.size(), 1u) << i;
    EXPECT_EQ(out[0].seq, f.seq);  // wraps 65535 -> 0
    EXPECT_NEAR(out[0].command.left_clutch, c.left_clutch, 0.5e-4);
    EXPECT_NEAR(out[0].command.right_clutch, c.right_clutch, 0.5e-4);
    EXPECT_NEAR(out[0].command.main_clutch, c.main_clutch, 0.5e-4);
    EXPECT_NEAR(out[0].command.brake, c.brake, 0.5e-4);
    EXPECT_NEAR(out[0].command.throttle, c.throttle, 0.5e-4);
    EXPECT_EQ(out[0].command.gear, c.gear);
    EXPECT_EQ(out[0].flags, f.flags);
    EXPECT_EQ(out[0].reason, f.reason);
  }
  EXPECT_EQ(dec.stats().frames, 2000);
  EXPECT_EQ(dec.stats().crc_errors + dec.stats().bad_frames + dec.stats().skipped_bytes, 0);
  // Exactly representable values come back exactly; the encoder clamps what it is given.
  const auto exact = FrameDecoder().push(encode_frame(frame(1, driving())));
  ASSERT_EQ(exact.size(), 1u);
  expect_same(exact[0], frame(1, driving()));
  Command wild;
  wild.left_clutch = 7.0;
  wild.right_clutch = -1.0;
  wild.main_clutch = std::nan("");
  wild.gear = 1000;
  const auto clamped = FrameDecoder().push(encode_frame(frame(2, wild)));
  ASSERT_EQ(clamped.size(), 1u);
  EXPECT_EQ(clamped[0].command.left_clutch, 1.0);
  EXPECT_EQ(clamped[0].command.right_clutch, 0.0);
  EXPECT_EQ(clamped[0].command.main_clutch, 0.0);
  EXPECT_EQ(clamped[0].command.gear, 127);
}

Bytes stream_of(int n) {
  Bytes all;
  for (int i = 0; i < n; ++i) {
    const Bytes b =
        encode_frame(frame(static_cast<std::uint16_t>(i), i % 2 ? driving() : Command::safe(),
                           i % 2 ? 0 : flag::kSafe, i % 2 ? Reason::kNone : Reason::kWatchdog));
    all.insert(all.end(), b.begin(), b.end());
  }
  return all;
}

TEST(ActuationDecoder, AnyChunkingGivesTheSameFrames) {
  const Bytes all = stream_of(50);
  for (std::size_t chunk : {1u, 2u, 5u, 21u, 22u, 23u, 1000u}) {
    FrameDecoder dec;
    std::vector<Frame> got;
    for (std::size_t i = 0; i < all.size(); i += chunk) {
      const std::size_t n = std::min(chunk, all.size() - i);
      for (const Frame& f : dec.push(all.data() + i, n)) got.push_back(f);
      EXPECT_LT(dec.buffered(), kFrameSize);
    }
    ASSERT_EQ(got.size(), 50u) << "chunk " << chunk;
    for (int i = 0; i < 50; ++i) EXPECT_EQ(got[i].seq, i);
  }
}

TEST(ActuationDecoder, ResynchronisesAfterGarbage) {
  std::mt19937 rng(3);
  Bytes in;
  int good = 0;
  for (int i = 0; i < 100; ++i) {
    // Garbage, often holding start bytes and plausible headers.
    const int junk = static_cast<int>(rng() % 40);
    for (int j = 0; j < junk; ++j) {
      const std::uint32_t r = rng() % 4;
      in.push_back(r == 0   ? kStartByte
                   : r == 1 ? 0x11
                   : r == 2 ? 17
                            : static_cast<std::uint8_t>(rng()));
    }
    const Bytes b = encode_frame(frame(static_cast<std::uint16_t>(1000 + i), driving()));
    in.insert(in.end(), b.begin(), b.end());
    ++good;
  }
  FrameDecoder dec;
  const auto got = dec.push(in);
  ASSERT_EQ(got.size(), static_cast<std::size_t>(good));
  for (int i = 0; i < good; ++i) EXPECT_EQ(got[i].seq, 1000 + i);
  EXPECT_GT(dec.stats().skipped_bytes, 0);
}

TEST(ActuationDecoder, EverySingleBitErrorIsRejectedAndTheNextFrameStillDecodes) {
  const Bytes a = encode_frame(frame(0x1234, driving()));
  const Bytes b = encode_frame(frame(0x1235, Command::safe(), flag::kSafe, Reason::kDegradedPose));
  for (std::size_t byte = 0; byte < a.size(); ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      Bytes in = a;
      in[byte] ^= static_cast<std::uint8_t>(1u << bit);
      in.insert(in.end(), b.begin(), b.end());
      FrameDecoder dec;
      const auto got = dec.push(in);
      ASSERT_EQ(got.size(), 1u) << "byte " << byte << " bit " << bit;
      EXPECT_EQ(got[0].seq, 0x1235);
      EXPECT_EQ(got[0].reason, Reason::kDegradedPose);
      const auto& s = dec.stats();
      EXPECT_GE(s.crc_errors + s.bad_frames + s.skipped_bytes, 1)
          << "byte " << byte << " bit " << bit;
    }
  }
}

TEST(ActuationDecoder, TruncatedFrameThenAGoodOne) {
  const Bytes a = encode_frame(frame(1, driving()));
  const Bytes b = encode_frame(frame(2, driving()));
  Bytes in(a.begin(), a.begin() + 10);
  in.insert(in.end(), b.begin(), b.end());
  FrameDecoder dec;
  const auto got = dec.push(in);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].seq, 2);
  EXPECT_EQ(dec.stats().crc_errors, 1);
  // A frame cut at the end waits for its rest.
  FrameDecoder d2;
  EXPECT_TRUE(d2.push(a.data(), 21).empty());
  EXPECT_EQ(d2.buffered(), 21u);
  ASSERT_EQ(d2.push(a.data() + 21, 1).size(), 1u);
  EXPECT_EQ(d2.buffered(), 0u);
}

// A frame with a correct checksum over fields a v1 sender never writes.
Bytes with_crc(Bytes b) {
  const std::uint16_t crc = crc16_ccitt(b.data() + 1, 19);
  b[20] = static_cast<std::uint8_t>(crc & 0xFF);
  b[21] = static_cast<std::uint8_t>(crc >> 8);
  return b;
}

TEST(ActuationDecoder, RejectsOutOfRangeFieldsUnderAValidCrc) {
  const Bytes good = encode_frame(frame(9, driving()));
  const auto mutate = [&](std::size_t at, std::uint8_t v) {
    Bytes b = good;
    b[at] = v;
    return with_crc(b);
  };
  const std::vector<Bytes> bad = {
      mutate(12, 0x28),  // brake 0x2800 = 10240 > 10000
      mutate(16, 0x08),  // unknown flag bit
      mutate(17, 7),     // unknown reason
      mutate(18, 1),     // reserved not 0
      mutate(1, 0x21),   // version 2
      mutate(1, 0x12),   // type 2
      mutate(2, 16),     // wrong length
  };
  for (std::size_t i = 0; i < bad.size(); ++i) {
    FrameDecoder dec;
    Bytes in = bad[i];
    in.insert(in.end(), good.begin(), good.end());
    const auto got = dec.push(in);
    ASSERT_EQ(got.size(), 1u) << i;
    EXPECT_EQ(got[0].seq, 9);
    EXPECT_EQ(dec.stats().bad_frames, 1) << i;
  }
}

TEST(ActuationDecoder, StartBytesInsideTheFrameDoNotConfuseIt) {
  Command c = driving();
  c.throttle = 0.4261;  // 4261 = 0x10A5: a start byte in the payload
  const Frame f = frame(0xA5A5, c, flag::kSafe, Reason::kNone);
  FrameDecoder dec;
  Bytes in = {kStartByte, kStartByte};  // stray start bytes first
  const Bytes b = encode_frame(f);
  in.insert(in.end(), b.begin(), b.end());
  const auto got = dec.push(in);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].seq, 0xA5A5);
  EXPECT_NEAR(got[0].command.throttle, 0.4261, 1e-12);
}

TEST(ActuationCommand, Validation) {
  std::string why;
  EXPECT_TRUE(is_valid_command(driving(), -2, 6, &why));
  Command c = driving();
  c.brake = std::nan("");
  EXPECT_FALSE(is_valid_command(c, -2, 6, &why));
  EXPECT_NE(why.find("brake"), std::string::npos);
  c = driving();
  c.throttle = 1.0001;
  EXPECT_FALSE(is_valid_command(c, -2, 6, &why));
  EXPECT_NE(why.find("throttle"), std::string::npos);
  c = driving();
  c.gear = 7;
  EXPECT_FALSE(is_valid_command(c, -2, 6, &why));
  EXPECT_NE(why.find("gear 7"), std::string::npos);
}

}  // namespace
}  // namespace furrow::actuation
