// SPDX-License-Identifier: Apache-2.0
// furrow-plugin-scanner: loads plugin libraries on behalf of a `furrow` process (or any host of
// NodeRegistry), so that a library that crashes, calls exit() or hangs in its static constructors
// takes down this helper instead of the host. The host reads, on the file descriptor given with
// --fd, "B <i>" before and "D <i>" after library i; a missing "D" names the culprit. Like
// GStreamer's gst-plugin-scanner (docs/plugin_abi.md, "Crashes"). Not meant to be run by hand.
//
//   furrow-plugin-scanner --fd 3 LIB.so...
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <string>
#include <vector>

#include "furrow/registry.hpp"

int main(int argc, char** argv) {
  if (argc < 3 || std::strcmp(argv[1], "--fd") != 0) {
    std::cerr << "usage: furrow-plugin-scanner --fd N LIB.so...  (run by furrow, not by hand)\n";
    return 2;
  }
  const int fd = std::atoi(argv[2]);
  std::vector<std::string> paths(argv + 3, argv + argc);
  return furrow::run_plugin_scanner(fd, paths);
}
