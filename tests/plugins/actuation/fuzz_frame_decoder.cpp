// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: arbitrary bytes through the actuator link's decoders
// (plugins/actuation/frame.cpp, compiled into the fuzzer for coverage and sanitizers): command
// frames (the vehicle's side) and acknowledgements (the computer's side). Checks, besides crashes
// and sanitizer reports: the same bytes give the same frames whatever the chunking (the first byte
// picks the chunk size), a decoder never holds a whole frame, every frame it accepts has in-range
// fields and re-encodes to bytes that decode to the same frame. Seeds in fuzz_corpus/
// (make_fuzz_corpus.py); build with -DFURROW_FUZZ=ON and clang++ (tests/CMakeLists.txt).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "actuation/frame.hpp"

namespace {

namespace a = furrow::actuation;

void check(bool ok) {
  if (!ok) std::abort();
}

bool same(const a::Frame& x, const a::Frame& y) {
  return x.seq == y.seq && x.session == y.session && x.tx_ms == y.tx_ms &&
         x.validity_ms == y.validity_ms && x.command == y.command && x.flags == y.flags &&
         x.reason == y.reason;
}
bool same(const a::Ack& x, const a::Ack& y) {
  return x.seq == y.seq && x.session == y.session && x.safe == y.safe && x.reason == y.reason;
}

void check_fields(const a::Frame& f) {
  for (double v : {f.command.left_clutch, f.command.right_clutch, f.command.main_clutch,
                   f.command.brake, f.command.throttle}) {
    check(v >= 0.0 && v <= 1.0);
  }
  check(static_cast<std::uint8_t>(f.reason) <= a::kMaxReason);
  check((f.flags & ~a::flag::kKnown) == 0);
  check(f.session != 0 && f.validity_ms >= 1 && f.validity_ms <= a::kMaxValidityMs);
}
void check_fields(const a::Ack& k) {
  check(k.session != 0 && static_cast<std::uint8_t>(k.reason) <= a::kMaxReceiverReason);
}
std::vector<std::uint8_t> encode(const a::Frame& f) { return a::encode_frame(f); }
std::vector<std::uint8_t> encode(const a::Ack& k) { return a::encode_ack(k); }

template <class Decoder>
void run(const std::uint8_t* data, std::size_t size, std::size_t frame_size) {
  Decoder whole;
  const auto all = whole.push(data, size);
  check(whole.buffered() < frame_size);
  const std::size_t chunk = size > 0 ? 1 + data[0] % 31 : 1;
  Decoder split;
  decltype(whole.push(data, size)) parts;
  for (std::size_t i = 0; i < size; i += chunk) {
    const std::size_t n = chunk < size - i ? chunk : size - i;
    for (const auto& f : split.push(data + i, n)) parts.push_back(f);
    check(split.buffered() < frame_size);
  }
  check(parts.size() == all.size());
  check(split.stats().frames == whole.stats().frames);
  for (std::size_t i = 0; i < all.size(); ++i) {
    check(same(all[i], parts[i]));
    check_fields(all[i]);
    const std::vector<std::uint8_t> again = encode(all[i]);
    check(again.size() == frame_size);
    const auto back = Decoder().push(again);
    check(back.size() == 1 && same(back[0], all[i]));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  run<a::FrameDecoder>(data, size, a::kFrameSize);
  run<a::AckDecoder>(data, size, a::kAckSize);
  return 0;
}
