// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: arbitrary bytes through the io.subscribe wire decoder (plugins/io/wire.cpp,
// instrumented in the fuzz build): decode_frame, the clock-sync replies and ClockSync as the
// subscriber feeds them (every field of a reply comes from the peer). Besides crashes and
// sanitizer reports: a rejected frame says why; an accepted data frame re-encodes, and its
// re-encoding decodes to the same header and encodes to the same bytes again (one normalisation at
// most, e.g. of NaN payloads). Seeds in fuzz_corpus/wire/; see docs/testing.md.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "furrow/clock.hpp"
#include "io/wire.hpp"

namespace {

namespace wire = furrow::io::wire;

void check(bool ok) {
  if (!ok) std::abort();
}

bool same_header(const wire::FrameHeader& a, const wire::FrameHeader& b) {
  return a.kind == b.kind && a.session == b.session && a.seq == b.seq && a.send_ns == b.send_ns &&
         a.stamp == b.stamp && a.type == b.type;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  wire::FrameHeader header;
  furrow::Packet packet;
  std::string error;
  if (!wire::decode_frame(data, size, header, packet, error)) {
    check(!error.empty());
  } else if (header.kind == wire::FrameKind::kData) {
    check(!packet.empty() && packet.type_name() == header.type && packet.stamp() == header.stamp);
    std::string once, twice;
    check(wire::encode_data(packet, header, once, error));
    wire::FrameHeader h2;
    furrow::Packet p2;
    check(wire::decode_frame(once.data(), once.size(), h2, p2, error));
    check(same_header(header, h2));
    check(wire::encode_data(p2, h2, twice, error));
    check(once == twice);
  } else {
    const std::string control = wire::encode_control(header);
    wire::FrameHeader h2;
    furrow::Packet p2;
    check(wire::decode_frame(control.data(), control.size(), h2, p2, error));
    check(h2.kind == header.kind && h2.session == header.session && h2.seq == header.seq);
  }

  std::int64_t t1 = 0, t2 = 0, t3 = 0;
  if (wire::decode_sync_request(data, size, t1)) {
    check(wire::encode_sync_request(t1) ==
          std::string(reinterpret_cast<const char*>(data), size));
  }
  if (wire::decode_sync_reply(data, size, t1, t2, t3)) {
    // As Subscribe::poll_time_socket does: the reply's three stamps are the peer's word.
    static wire::ClockSync sync;
    sync.add(t1, t2, t3, furrow::monotonic_ns());
    check(sync.delay_ns() >= 0);
  }
  return 0;
}
