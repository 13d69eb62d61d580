// SPDX-License-Identifier: Apache-2.0
// furrow-actuation-decode: actuator frames (a dry-run file of actuation.sink, or a capture of the
// serial line) -> CSV on stdout, one line per valid frame; the decoder's counts on stderr.
//
//   furrow-actuation-decode out/actuation/frames.bin > frames.csv
//   furrow-actuation-decode - < /dev/ttyUSB1        (reads stdin until end of file)
//
// Columns: seq,session,tx_ms,validity_ms,left_clutch,right_clutch,main_clutch,brake,throttle,gear,
// safe,latched,closing,reason. Exit status 0 when every byte belonged to a valid frame, 1 when something was skipped or
// rejected, 2 when the file cannot be read.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <vector>

#include "actuation/frame.hpp"
#include "furrow/cli_parse.hpp"

int main(int argc, char** argv) {
  using namespace furrow::actuation;
  std::string path;
  furrow::cli::App app(
      "furrow-actuation-decode",
      "Actuator frames (a dry-run file of actuation.sink, or a capture of the serial line) -> CSV "
      "on stdout, one line per valid frame; the decoder's counts on stderr.");
  app.add_option("FILE", path, "the frames ('-': stdin until end of file)")->required();
  app.footer(
      "Exit status: 0 every byte belonged to a valid frame, 1 something was skipped or rejected, "
      "2 bad usage or the file cannot be read.");
  if (const auto done = furrow::cli::parse(app, {argv + 1, argv + argc}, std::cout, std::cerr)) {
    return *done;
  }
  std::ifstream file;
  std::istream* in = &std::cin;
  if (path != "-") {
    file.open(path, std::ios::binary);
    if (!file) {
      std::cerr << "furrow-actuation-decode: cannot read '" << path << "'\n";
      return 2;
    }
    in = &file;
  }
  FrameDecoder decoder;
  std::printf(
      "seq,session,tx_ms,validity_ms,left_clutch,right_clutch,main_clutch,brake,throttle,gear,safe,"
      "latched,closing,reason\n");
  std::vector<char> chunk(4096);
  while (*in) {
    in->read(chunk.data(), static_cast<std::streamsize>(chunk.size()));
    const auto n = static_cast<std::size_t>(in->gcount());
    if (n == 0) break;
    for (const Frame& f : decoder.push(reinterpret_cast<const std::uint8_t*>(chunk.data()), n)) {
      const Command& c = f.command;
      std::printf("%u,%u,%u,%u,%.4f,%.4f,%.4f,%.4f,%.4f,%d,%d,%d,%d,%s\n",
                  static_cast<unsigned>(f.seq), static_cast<unsigned>(f.session),
                  static_cast<unsigned>(f.tx_ms), static_cast<unsigned>(f.validity_ms),
                  c.left_clutch, c.right_clutch, c.main_clutch, c.brake, c.throttle, c.gear,
                  (f.flags & flag::kSafe) ? 1 : 0, (f.flags & flag::kLatched) ? 1 : 0,
                  (f.flags & flag::kClosing) ? 1 : 0, to_string(f.reason));
    }
  }
  const DecoderStats& s = decoder.stats();
  const auto trailing = static_cast<long long>(decoder.buffered());
  std::fprintf(
      stderr,
      "frames %lld, crc_errors %lld, bad_frames %lld, skipped_bytes %lld, trailing_bytes %lld\n",
      static_cast<long long>(s.frames), static_cast<long long>(s.crc_errors),
      static_cast<long long>(s.bad_frames), static_cast<long long>(s.skipped_bytes), trailing);
  return (s.crc_errors || s.bad_frames || s.skipped_bytes || trailing) ? 1 : 0;
}
