// SPDX-License-Identifier: Apache-2.0
// furrow-actuation-receiver: the reference receiver of the actuator link (docs/actuation.md,
// "What the receiver must do"). It runs the vehicle's rules (actuation/receiver.hpp) on a serial
// port or on a pseudo-terminal it creates, acknowledges every intact frame on the same line, and
// prints what the vehicle would apply, one CSV line per change, so a graph can be rehearsed
// against it without the tractor:
//
//   furrow-actuation-receiver --pty                    # prints the terminal to give the sink
//   furrow run graphs/tractor_live.yaml --var radio=/dev/pts/N ...
//   furrow-actuation-receiver /dev/ttyUSB1 --baud 9600 # the second XBee of a bench set-up
//
// Columns: t_s (since start, this machine's CLOCK_MONOTONIC), safe, reason, seq, left_clutch,
// right_clutch, main_clutch, brake, throttle, gear, age_ms (of the newest frame on arrival). The
// receiver's counters go to stderr at the end (SIGINT/SIGTERM, or the line closing). Firmware
// implements the same rules; this program is their executable statement.
#include <poll.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "actuation/receiver.hpp"
#include "common/serial_link.hpp"
#include "furrow/cli_parse.hpp"

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace furrow::actuation;
  std::string device;
  bool pty = false, ack = true;
  int baud = 9600;
  ReceiverOptions options;
  furrow::cli::App app(
      "furrow-actuation-receiver",
      "Applies the vehicle's rules to the actuator frames arriving on DEVICE (or on a new\n"
      "pseudo-terminal), acknowledges them, prints the applied state as CSV (docs/actuation.md).");
  app.add_option("DEVICE", device, "the serial port (e.g. /dev/ttyUSB1)");
  app.add_flag("--pty", pty, "create a pseudo-terminal instead and print its name");
  app.add_option("--baud", baud, "serial speed")->check(furrow::cli::positive());
  app.add_option_function<long>(
         "--max-validity-ms", [&](long v) { options.max_validity_ns = v * 1'000'000; },
         "longest validity a frame may claim")
      ->check(furrow::cli::positive());
  app.add_option_function<long>(
         "--settle-ms", [&](long v) { options.settle_ns = v * 1'000'000; },
         "time the actuators take to settle")
      ->check(furrow::cli::positive());
  bool no_ack = false;
  app.add_flag("--no-ack", no_ack, "do not acknowledge frames");
  if (const auto done = furrow::cli::parse(app, {argv + 1, argv + argc}, std::cout, std::cerr)) {
    return *done;
  }
  ack = !no_ack;
  if (pty == !device.empty()) {
    return furrow::cli::usage_error(app, "give either DEVICE or --pty", std::cerr);
  }

  // The line: a serial port through furrow_serial, or the master side of a new pseudo-terminal.
  std::unique_ptr<furrow::serial::SerialLink> port;
  int master = -1, slave = -1;
  if (pty) {
    char name[256] = {};
    if (::openpty(&master, &slave, name, nullptr, nullptr) != 0) {
      std::fprintf(stderr, "furrow-actuation-receiver: openpty failed: %s\n", std::strerror(errno));
      return 1;
    }
    termios tio{};
    ::tcgetattr(slave, &tio);
    ::cfmakeraw(&tio);
    ::tcsetattr(slave, TCSANOW, &tio);
    std::fprintf(stderr, "furrow-actuation-receiver: listening on %s\n", name);
  } else {
    std::string error;
    port = furrow::serial::open_serial_port(device, baud, &error);
    if (!port) {
      std::fprintf(stderr, "furrow-actuation-receiver: %s\n", error.c_str());
      return 1;
    }
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);

  Receiver receiver(options);
  const std::int64_t t0 = now_ns();
  std::printf("t_s,safe,reason,seq,left_clutch,right_clutch,main_clutch,brake,throttle,gear,age_ms\n");
  std::fflush(stdout);
  ReceiverOutput last;
  bool printed = false;
  std::vector<std::uint8_t> acks;
  std::uint8_t buf[512];
  while (!g_stop) {
    long n = 0;
    if (master >= 0) {
      pollfd p{master, POLLIN, 0};
      if (::poll(&p, 1, 2) > 0) n = ::read(master, buf, sizeof buf);
      if (n < 0 && errno != EAGAIN && errno != EINTR && errno != EIO) break;
      if (n < 0) n = 0;
    } else {
      n = port->read(buf, sizeof buf);
      if (n < 0) {
        std::fprintf(stderr, "furrow-actuation-receiver: %s\n", port->last_error().c_str());
        break;
      }
      if (n == 0) ::usleep(2000);
    }
    const std::int64_t now = now_ns();
    if (n > 0) {
      acks.clear();
      receiver.on_bytes(now, buf, static_cast<std::size_t>(n), ack ? &acks : nullptr);
      if (!acks.empty()) {
        if (master >= 0) {
          (void)!::write(master, acks.data(), acks.size());
        } else {
          (void)port->try_write(acks);
        }
      }
    }
    const ReceiverOutput out = receiver.tick(now);
    if (!printed || out.safe != last.safe || out.reason != last.reason ||
        out.command != last.command) {
      const Command& c = out.command;
      std::printf("%.3f,%d,%s,%u,%.4f,%.4f,%.4f,%.4f,%.4f,%d,%.1f\n", (now - t0) * 1e-9,
                  out.safe ? 1 : 0, to_string(out.reason), static_cast<unsigned>(out.seq),
                  c.left_clutch, c.right_clutch, c.main_clutch, c.brake, c.throttle, c.gear,
                  receiver.last_age_ns() * 1e-6);
      std::fflush(stdout);
      last = out;
      printed = true;
    }
  }
  const ReceiverStats& s = receiver.stats();
  std::fprintf(stderr,
               "frames %lld, applied %lld, safe_frames %lld, stale_frames %lld, unsettled_frames "
               "%lld, out_of_order %lld, sessions %lld, expiries %lld, crc_errors %lld, bad_frames "
               "%lld, skipped_bytes %lld\n",
               static_cast<long long>(s.frames), static_cast<long long>(s.applied),
               static_cast<long long>(s.safe_frames), static_cast<long long>(s.stale_frames),
               static_cast<long long>(s.unsettled_frames), static_cast<long long>(s.out_of_order),
               static_cast<long long>(s.sessions), static_cast<long long>(s.expiries),
               static_cast<long long>(s.decoder.crc_errors),
               static_cast<long long>(s.decoder.bad_frames),
               static_cast<long long>(s.decoder.skipped_bytes));
  if (master >= 0) ::close(master);
  if (slave >= 0) ::close(slave);
  return 0;
}
