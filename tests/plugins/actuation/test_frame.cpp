// SPDX-License-Identifier: Apache-2.0
// Actuator frames (plugins/actuation/frame.hpp, version 2): byte layout of the command frame and
// of the acknowledgement (against seeds an independent Python encoder wrote), CRC-16/CCITT-FALSE
// check value, round trips, the streaming decoders on chunked input, garbage, truncation, every
// single-bit corruption of a frame, fields out of range under a valid checksum, and each decoder
// rejecting the other's frames.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <random>
#include <vector>

#include "actuation/frame.hpp"
#include "test_data.hpp"

namespace furrow::actuation {
namespace {

using Bytes = std::vector<std::uint8_t>;

// left, right, main clutch, brake, throttle, gear
Command driving() { return Command{1.0, 0.25, 1.0, 0.0, 0.8, 3}; }

Frame frame(std::uint16_t seq, Command c, std::uint8_t flags = 0, Reason r = Reason::kNone) {
  Frame f;
  f.seq = seq;
  f.session = 0x1234;
  f.tx_ms = 1000u + 50u * seq;
  f.validity_ms = 200;
  f.command = c;
  f.flags = flags;
  f.reason = r;
  return f;
}

void expect_same(const Frame& a, const Frame& b) {
  EXPECT_EQ(a.seq, b.seq);
  EXPECT_EQ(a.session, b.session);
  EXPECT_EQ(a.tx_ms, b.tx_ms);
  EXPECT_EQ(a.validity_ms, b.validity_ms);
  EXPECT_EQ(a.command, b.command);
  EXPECT_EQ(a.flags, b.flags);
  EXPECT_EQ(a.reason, b.reason);
}

Bytes seed(const std::string& name) {
  std::ifstream in(std::string(::furrow::test::source_dir()) + "/tests/plugins/actuation/fuzz_corpus/" +
                       name,
                   std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(ActuationFrame, CrcCheckValue) {
  const std::string s = "123456789";
  EXPECT_EQ(crc16_ccitt(reinterpret_cast<const std::uint8_t*>(s.data()), s.size()), 0x29B1);
}

TEST(ActuationFrame, LayoutIsByteExact) {
  Frame safe = frame(0x0102, Command::safe(), flag::kSafe | flag::kLatched, Reason::kWatchdog);
  safe.session = 0xBEEF;
  safe.tx_ms = 0x01020304;
  safe.validity_ms = 250;
  const Bytes b = encode_frame(safe);
  ASSERT_EQ(b.size(), kFrameSize);
  ASSERT_EQ(b.size(), 28u);
  const Bytes head = {0xA5, 0x21, 23,                // start, version 2 / type 1, length
                      0x02, 0x01,                    // seq LE
                      0xEF, 0xBE,                    // session
                      0x04, 0x03, 0x02, 0x01,        // tx_ms
                      250,  0,                       // validity_ms
                      0,    0,    0, 0, 0, 0,        // left, right, main clutch released
                      0x10, 0x27,                    // brake 10000
                      0,    0,                       // throttle
                      0,                             // gear
                      0x03, 2};                      // flags SAFE|LATCHED, reason watchdog
  EXPECT_EQ(Bytes(b.begin(), b.begin() + 26), head);
  const std::uint16_t crc = crc16_ccitt(b.data() + 1, 25);
  EXPECT_EQ(b[26], crc & 0xFF);
  EXPECT_EQ(b[27], crc >> 8);
  // Reverse gear is a signed byte; 0.25 -> 2500.
  const Bytes d = encode_frame(frame(0, [] {
    Command c = driving();
    c.gear = -1;
    return c;
  }()));
  EXPECT_EQ(d[15], 2500 & 0xFF);
  EXPECT_EQ(d[16], 2500 >> 8);
  EXPECT_EQ(d[23], 0xFF);
  // The worked example of docs/actuation.md (tests/plugins/actuation/fuzz_corpus/one_frame.bin,
  // written by make_fuzz_corpus.py, an independent Python encoder): seq 7, session 0x1234,
  // tx 1000 ms, validity 200 ms, clutches 1 / 0.25 / 1, brake 0, throttle 0.5, gear 2.
  Command ex = driving();
  ex.throttle = 0.5;
  ex.gear = 2;
  Frame f = frame(7, ex);
  f.tx_ms = 1000;
  const Bytes want = {0xa5, 0x21, 0x17, 0x07, 0x00, 0x34, 0x12, 0xe8, 0x03, 0x00,
                      0x00, 0xc8, 0x00, 0x10, 0x27, 0xc4, 0x09, 0x10, 0x27, 0x00,
                      0x00, 0x88, 0x13, 0x02, 0x00, 0x00, 0x5b, 0xec};
  EXPECT_EQ(encode_frame(f), want);
  const Bytes file = seed("one_frame.bin");
  EXPECT_EQ(file, want);
  // The acknowledgement of that frame: the vehicle drives (not safe), reason driving.
  const Bytes ack = {0xa5, 0x22, 0x06, 0x07, 0x00, 0x34, 0x12, 0x00, 0x00, 0x8f, 0x67};
  EXPECT_EQ(encode_ack(Ack{7, 0x1234, false, ReceiverReason::kDriving}), ack);
  const Bytes ack_file = seed("one_ack.bin");
  EXPECT_EQ(ack_file, ack);
  ASSERT_EQ(ack.size(), kAckSize);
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
    Frame f = frame(static_cast<std::uint16_t>(65530 + i), c, static_cast<std::uint8_t>(i % 8),
                    static_cast<Reason>(i % (kMaxReason + 1)));
    f.session = static_cast<std::uint16_t>(1 + rng() % 65535);
    f.tx_ms = static_cast<std::uint32_t>(rng());
    f.validity_ms = static_cast<std::uint16_t>(1 + rng() % kMaxValidityMs);
    const auto out = dec.push(encode_frame(f));
    ASSERT_EQ(out.size(), 1u) << i;
    EXPECT_EQ(out[0].seq, f.seq);  // wraps 65535 -> 0
    EXPECT_EQ(out[0].session, f.session);
    EXPECT_EQ(out[0].tx_ms, f.tx_ms);
    EXPECT_EQ(out[0].validity_ms, f.validity_ms);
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
  Frame wf = frame(2, wild);
  wf.session = 0;         // -> 1
  wf.validity_ms = 0;     // -> 1
  const auto clamped = FrameDecoder().push(encode_frame(wf));
  ASSERT_EQ(clamped.size(), 1u);
  EXPECT_EQ(clamped[0].command.left_clutch, 1.0);
  EXPECT_EQ(clamped[0].command.right_clutch, 0.0);
  EXPECT_EQ(clamped[0].command.main_clutch, 0.0);
  EXPECT_EQ(clamped[0].command.gear, 127);
  EXPECT_EQ(clamped[0].session, 1);
  EXPECT_EQ(clamped[0].validity_ms, 1);
  Frame long_valid = frame(3, driving());
  long_valid.validity_ms = 65535;
  EXPECT_EQ(FrameDecoder().push(encode_frame(long_valid))[0].validity_ms, kMaxValidityMs);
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
  for (std::size_t chunk : {1u, 2u, 5u, 27u, 28u, 29u, 1000u}) {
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
                   : r == 1 ? 0x21
                   : r == 2 ? 23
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
  EXPECT_TRUE(d2.push(a.data(), 27).empty());
  EXPECT_EQ(d2.buffered(), 27u);
  ASSERT_EQ(d2.push(a.data() + 27, 1).size(), 1u);
  EXPECT_EQ(d2.buffered(), 0u);
}

// A frame with a correct checksum over fields a sender never writes.
Bytes with_crc(Bytes b) {
  const std::size_t n = b.size();
  const std::uint16_t crc = crc16_ccitt(b.data() + 1, n - 3);
  b[n - 2] = static_cast<std::uint8_t>(crc & 0xFF);
  b[n - 1] = static_cast<std::uint8_t>(crc >> 8);
  return b;
}

TEST(ActuationDecoder, RejectsOutOfRangeFieldsUnderAValidCrc) {
  const Bytes good = encode_frame(frame(9, driving()));
  const auto mutate = [&](std::size_t at, std::uint8_t v) {
    Bytes b = good;
    b[at] = v;
    return with_crc(b);
  };
  const auto mutate2 = [&](std::size_t at, std::uint8_t lo, std::uint8_t hi) {
    Bytes b = good;
    b[at] = lo;
    b[at + 1] = hi;
    return with_crc(b);
  };
  const std::vector<Bytes> bad = {
      mutate(20, 0x28),           // brake 0x2800 = 10240 > 10000
      mutate(24, 0x08),           // unknown flag bit
      mutate(25, 8),              // unknown reason
      mutate2(5, 0, 0),           // session 0
      mutate2(11, 0, 0),          // validity 0
      mutate2(11, 0x61, 0xEA),    // validity 60001 ms
      mutate(1, 0x11),            // version 1
      mutate(1, 0x22),            // an acknowledgement's header
      mutate(2, 22),              // wrong length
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
  Frame f = frame(0xA5A5, c, flag::kSafe, Reason::kNone);
  f.session = 0xA5A5;
  f.tx_ms = 0xA5A5A5A5u;
  FrameDecoder dec;
  Bytes in = {kStartByte, kStartByte};  // stray start bytes first
  const Bytes b = encode_frame(f);
  in.insert(in.end(), b.begin(), b.end());
  const auto got = dec.push(in);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].seq, 0xA5A5);
  EXPECT_NEAR(got[0].command.throttle, 0.4261, 1e-12);
}

TEST(ActuationAck, RoundTripAndEachDecoderRejectsTheOtherKind) {
  AckDecoder acks;
  for (int i = 0; i < 200; ++i) {
    const Ack a{static_cast<std::uint16_t>(65500 + i), static_cast<std::uint16_t>(1 + i),
                i % 2 == 0, static_cast<ReceiverReason>(i % (kMaxReceiverReason + 1))};
    const auto got = acks.push(encode_ack(a));
    ASSERT_EQ(got.size(), 1u);
    EXPECT_EQ(got[0].seq, a.seq);
    EXPECT_EQ(got[0].session, a.session);
    EXPECT_EQ(got[0].safe, a.safe);
    EXPECT_EQ(got[0].reason, a.reason);
  }
  // The line carries one kind each way; a decoder hunting for one never accepts the other.
  const Bytes cmd = encode_frame(frame(5, driving()));
  const Bytes ack = encode_ack(Ack{5, 0x1234, false, ReceiverReason::kDriving});
  FrameDecoder fd;
  EXPECT_TRUE(fd.push(ack).empty());
  EXPECT_EQ(fd.stats().bad_frames, 1);
  ASSERT_EQ(fd.push(cmd).size(), 1u);
  AckDecoder ad;
  EXPECT_TRUE(ad.push(cmd).empty());
  EXPECT_GE(ad.stats().bad_frames, 1);
  ASSERT_EQ(ad.push(ack).size(), 1u);
  // Every single-bit error of an acknowledgement is detected.
  for (std::size_t byte = 0; byte < ack.size(); ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      Bytes in = ack;
      in[byte] ^= static_cast<std::uint8_t>(1u << bit);
      AckDecoder dec;
      for (const Ack& a : dec.push(in)) {
        ADD_FAILURE() << "accepted a corrupted acknowledgement: byte " << byte << " bit " << bit
                      << " seq " << a.seq;
      }
    }
  }
  // Fields out of range under a valid checksum: unknown state bit, unknown reason, session 0.
  for (const auto& [at, v] : std::vector<std::pair<std::size_t, std::uint8_t>>{{7, 2}, {8, 6}}) {
    Bytes b = ack;
    b[at] = v;
    EXPECT_TRUE(AckDecoder().push(with_crc(b)).empty()) << at;
  }
  Bytes zero = ack;
  zero[5] = zero[6] = 0;
  EXPECT_TRUE(AckDecoder().push(with_crc(zero)).empty());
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
