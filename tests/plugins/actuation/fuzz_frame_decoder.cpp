// libFuzzer target: arbitrary bytes through the actuator frame decoder
// (plugins/actuation/frame.cpp, compiled into the fuzzer for coverage and sanitizers). Checks,
// besides crashes and sanitizer reports: the same bytes give the same frames whatever the chunking
// (the first byte picks the chunk size), the decoder never holds a whole frame, every frame it
// accepts has in-range fields and re-encodes to bytes that decode to the same frame. Seeds in
// fuzz_corpus/; build with -DFURROW_FUZZ=ON and clang++ (tests/CMakeLists.txt).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "actuation/frame.hpp"

namespace {

using furrow::actuation::Frame;
using furrow::actuation::FrameDecoder;

void check(bool ok) {
  if (!ok) std::abort();
}

bool same(const Frame& a, const Frame& b) {
  return a.seq == b.seq && a.command == b.command && a.flags == b.flags && a.reason == b.reason;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace a = furrow::actuation;
  FrameDecoder whole;
  const std::vector<Frame> all = whole.push(data, size);
  check(whole.buffered() < a::kFrameSize);

  const std::size_t chunk = size > 0 ? 1 + data[0] % 31 : 1;
  FrameDecoder split;
  std::vector<Frame> parts;
  for (std::size_t i = 0; i < size; i += chunk) {
    const std::size_t n = chunk < size - i ? chunk : size - i;
    for (const Frame& f : split.push(data + i, n)) parts.push_back(f);
    check(split.buffered() < a::kFrameSize);
  }
  check(parts.size() == all.size());
  check(split.stats().frames == whole.stats().frames);
  for (std::size_t i = 0; i < all.size(); ++i) {
    const Frame& f = all[i];
    check(same(f, parts[i]));
    for (double v : {f.command.left_clutch, f.command.right_clutch, f.command.main_clutch,
                     f.command.brake, f.command.throttle}) {
      check(v >= 0.0 && v <= 1.0);
    }
    check(static_cast<std::uint8_t>(f.reason) <= a::kMaxReason);
    check((f.flags & ~a::flag::kKnown) == 0);
    const std::vector<std::uint8_t> again = a::encode_frame(f);
    check(again.size() == a::kFrameSize);
    const std::vector<Frame> back = FrameDecoder().push(again);
    check(back.size() == 1 && same(back[0], f));
  }
  return 0;
}
