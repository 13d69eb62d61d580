// SPDX-License-Identifier: Apache-2.0
#pragma once
// The clock of live stamps: CLOCK_MONOTONIC. Cameras stamp frames with it (capture.camera,
// capture.stereo_camera, io.capture_dataset's monotonic restamp), io.publish / io.subscribe use it
// for heartbeats and clock sync, actuation.sink measures stamp-to-wire latency on it. Header-only.
#include <cstdint>
#include <ctime>

namespace furrow {

// CLOCK_MONOTONIC now, in nanoseconds. On Linux this is also std::chrono::steady_clock's
// time_since_epoch() (libstdc++ and libc++ read CLOCK_MONOTONIC), so the two can be compared.
inline std::int64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace furrow
